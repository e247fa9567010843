// The Eq. (27) gather of a block of parcels for ParcelPush::Move: gas velocity, pressure gradient
// (as the buoyancy acceleration) and void fraction at each parcel's position, its slip, and its
// cell-centre stencil for the drag scatter, into a ParcelBlock.
//
// Three backends fill the block the same way:
//  - kPerParcel: GatherParcel for every parcel, by the lattices' edge rules (interpolation.h);
//  - kSimd:      an `omp simd` loop for the parcels inside the interior nodes of all four axes;
//  - kAvx2:      the same loop in explicit AVX2, four parcels per pass, each stencil's node pairs
//                read by 16-byte loads (builds with AVX2 only).
// The vector backends leave the parcels outside the interior nodes to GatherParcel. Between
// interior nodes every edge rule gives InteriorWeights' nodes and weights, and the vector loops do
// GatherParcel's operations in its order, so every backend gives the same bits
// (docs/determinism.md).
#pragma once

#include <cstddef>

#include "solver/interpolation.h"
#include "solver/parcel_block.h"

namespace riser::solver {

enum class GatherBackend { kPerParcel, kSimd, kAvx2 };

// The fastest backend this build has: kAvx2 with AVX2, else kSimd.
GatherBackend VectorGatherBackend();

// The frozen gas fields a block is gathered from, and the constants of Eq. (12) it needs.
struct GatherFields {
  Lattice u_faces;     // u and dp/dx
  Lattice v_faces;     // v
  Lattice dpdy_faces;  // dp/dy (shares the y-faces' nodes; may differ in the x edge rule)
  Lattice cells;       // eps_g and the drag scatter
  const double* gas_u = nullptr;  // on u_faces [m/s]
  const double* gas_v = nullptr;  // on v_faces [m/s]
  const double* dpdx = nullptr;   // on u_faces [Pa/m]
  const double* dpdy = nullptr;   // on dpdy_faces [Pa/m]
  const double* eps_g = nullptr;  // on cells [-]
  double inv_rho_s = 0;           // 1 / rho_s, 0 without buoyancy [m^3/kg]
  double gravity_net = 0;         // gravity less any implied hydrostatic buoyancy [m/s^2]
  double eps_g_min = 0;           // lower bound of the gathered void fraction [-]
};

// Eq. (27) for parcel (x, y) with velocity (u, v) into slot q of b, by the lattices' edge rules.
// Leaves b.interior[q] alone; the cell stencil goes to b.cell_stencil[q].
void GatherParcel(const GatherFields& g, double x, double y, double u, double v, int q,
                  ParcelBlock& b);

// Eq. (27) for parcels [first, first + nb) (nb <= ParcelBlock::kSize) into b[0..nb).
void GatherBlock(GatherBackend backend, const GatherFields& g, const ParcelState& p,
                 std::size_t first, int nb, ParcelBlock& b);

}  // namespace riser::solver
