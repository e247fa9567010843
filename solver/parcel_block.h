// The scratch of one block of parcels in ParcelPush::Move: what the Eq. (27) gather finds at each
// parcel (parcel_gather.h), the drag law's coefficient for it (drag_difelice.h), and the state the
// step of Eq. (12)-(17) gives it (parcel_series.h), for up to kDragBlock consecutive parcels.
// Slot q holds parcel first + q of the block; slots at and beyond the block's size hold nothing
// that is read.
//
// The arrays are 32-byte aligned because the AVX2 gather stores whole four-lane vectors into them.
#pragma once

#include "solver/drag_difelice.h"
#include "solver/interpolation.h"

namespace riser::solver {

// The start-of-step state of the parcels that a block reads, indexed by parcel (Parcels' arrays).
struct ParcelState {
  const double* x = nullptr;      // position [m]
  const double* y = nullptr;      // [m]
  const double* u = nullptr;      // velocity [m/s]
  const double* v = nullptr;      // [m/s]
  const double* omega = nullptr;  // spin [rad/s]
};

struct ParcelBlock {
  static constexpr int kSize = kDragBlock;

  // Eq. (27) at the start-of-step position.
  alignas(32) double gas_u[kSize];    // gas velocity at the parcel, x [m/s]
  alignas(32) double gas_v[kSize];    // gas velocity at the parcel, y [m/s]
  alignas(32) double accel_x[kSize];  // non-drag acceleration -dp/dx / rho_s [m/s^2]
  alignas(32) double accel_y[kSize];  // -dp/dy / rho_s - g (net of any implied buoyancy) [m/s^2]
  alignas(32) double eps_g[kSize];    // void fraction, bounded to [1 - eps_s_max, 1] [-]
  alignas(32) double slip_sq[kSize];  // |u_g - u_p|^2 at the step start [m^2/s^2]
  alignas(32) double drag_k[kSize];   // drag coefficient K of one real particle [kg/s]

  // The cell-centre stencil of each parcel, for the drag scatter. interior[q] = 1: the parcel is
  // inside the interior nodes of every lattice, and its stencil is the four nodes from
  // cell_node0[q] (i0, i0 + 1, i0 + row, i0 + row + 1) with weights cell_w0..cell_w3[q];
  // interior[q] = 0: cell_stencil[q] holds it.
  alignas(32) int interior[kSize];
  alignas(32) int cell_node0[kSize];  // first node of the interior cell stencil (field index)
  alignas(32) double cell_w0[kSize];  // Eq. (27) weights of the interior cell stencil [-]
  alignas(32) double cell_w1[kSize];
  alignas(32) double cell_w2[kSize];
  alignas(32) double cell_w3[kSize];
  Stencil cell_stencil[kSize];

  // The step of Eq. (12)-(17), before walls or wrap.
  alignas(32) double new_x[kSize];      // position at the step end [m]
  alignas(32) double new_y[kSize];      // [m]
  alignas(32) double new_u[kSize];      // velocity at the step end [m/s]
  alignas(32) double new_v[kSize];      // [m/s]
  alignas(32) double new_omega[kSize];  // spin at the step end [rad/s]
  alignas(32) double impulse_x[kSize];  // drag impulse on one real particle over the step [N s]
  alignas(32) double impulse_y[kSize];  // [N s]
  alignas(32) double drag_rate[kSize];  // K / m of the step (after any corrector pass) [1/s]
};

}  // namespace riser::solver
