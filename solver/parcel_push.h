// The parcel step driver (Sec. 3.2, 3.4-3.6 of the seed paper; docs/architecture.md steps 2, 3 and
// 5): gathers gas velocity, pressure gradient and void fraction to each parcel (Eq. 27,
// parcel_gather.h), advances translation (Eq. 12-16) and spin (corrected Eq. 17, parcel_series.h),
// applies the boundaries (side walls Eq. 30-31, inflow at the bottom, outflow at the top; or
// periodic wrap), and deposits the drag reaction (Eq. 10) and the solids fraction (Eq. 28-29 or
// slab) to the grid in a fixed order (band_deposit.h).
//
// Determinism: the per-parcel update is a pure function of the parcel and the frozen gas fields,
// run in an OpenMP loop when available; the deposits run in fixed chunks of parcels merged in
// chunk order (DepositBands), and removal, injection and counters serially in parcel order, so
// results are bit-identical for any thread count. Inflow positions come from CounterRng(seed,
// kInflow) keyed by (step, parcel id).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "solver/band_deposit.h"
#include "solver/case_params.h"
#include "solver/fields.h"
#include "solver/grid.h"
#include "solver/interpolation.h"
#include "solver/parcel_block.h"
#include "solver/parcel_gather.h"
#include "solver/parcels.h"
#include "solver/rotation_dennis.h"
#include "solver/wall_restitution.h"

namespace riser::solver {

// What happens at the domain edges.
//  kRiser:    side walls at x = 0 and x = W (Eq. 30-31, spin set to zero at contact), inflow at
//             y = 0, outflow at y = H; a parcel falling below y = 0 leaves through the inlet and
//             is counted separately (mass_out_bottom_kg).
//  kPeriodic: wrap in x and y; no inflow or outflow (periodic box scene).
enum class ParcelBoundary { kRiser, kPeriodic };

// The lattice of the cell-centred fields (eps_g, the drag and solids deposits) under a boundary
// mode: fold at walls, inlet and outlet (scattering conserves totals), wrap when periodic.
Lattice CellCentreLattice(const Grid& grid, ParcelBoundary boundary);

// Everything the parcel step needs, resolved from the case (FromCase) or set by a test.
struct ParcelPushConfig {
  double d_p = 1e-4;           // particle diameter [m]
  double rho_s = 1700;         // particle density [kg/m^3]
  double rho_g = 1.2;          // gas density [kg/m^3]
  double mu_g = 1.5e-5;        // gas viscosity used in the drag [Pa s]
  double gravity = 9.81;       // [m/s^2], acts in -y
  double real_per_parcel = 1;  // real particles per parcel
  DepthModel depth_model = DepthModel::kSlab;
  double depth_m = 0.01;         // slab depth [m] (kSlab)
  double eps_s_max = 0.63;       // void fraction bound: eps_g >= 1 - eps_s_max
  bool rotation = true;          // corrected Eq. (17) spin decay
  bool two_way_coupling = true;  // deposit the drag reaction into drag_x, drag_y
  bool deposit_solids = true;    // deposit eps_g (off: eps_g left as given, e.g. frozen gas)
  DragIntegration integration = DragIntegration::kExponential;
  // kExponential: the drag coefficient K of the step is re-evaluated this many times at the
  // step-averaged slip |u_g - (x1 - x0) / dt| of the previous pass (Picard corrector; 0 = frozen
  // start-of-step K). See parcel_motion.h.
  int drag_corrector_passes = 2;
  // ... only when h = dt K / m exceeds this: below it the frozen-K error is first order in a tiny
  // h (fall-distance error 1.7e-5 at h = 0.01, docs/parcels.md; the riser runs at h ~ 0.002) and
  // the passes would triple the cost of the drag.
  double drag_corrector_min_h = 0.02;
  WallLaw wall;  // Eq. (31) or constant restitution
  ParcelBoundary boundary = ParcelBoundary::kRiser;
  // Gas-velocity rule in the half-cell strip at the side walls (kRiser): kNoSlipGhost makes the
  // gathered tangential gas velocity vanish at the wall like the MAC no-slip ghost cells do;
  // kExtrapolate keeps Eq. (27) exact for linear fields up to the wall.
  EdgeRule wall_tangential_rule = EdgeRule::kNoSlipGhost;
  // Adds the buoyancy rho_g g / rho_s of a hydrostatic pressure that the fields' p does not hold
  // (the gas solver drops gravity when periodic in y and keeps only the periodic part of p).
  bool implied_hydrostatic_buoyancy = false;
  bool buoyancy = true;  // the -(pi/6) d^3 grad p term of Eq. (12) (off only to isolate drag)
  // Move's Eq. (27) gathers, and DepositSolids' stencils, in packets where every axis is interior
  // (the same bits as one parcel at a time; off only for the test that checks that).
  bool packet_gathers = true;
  double inflow_parcels_per_s = 0;  // parcels injected per second at y = 0 (kRiser)
  double inlet_velocity = 0;        // vertical velocity of injected parcels [m/s]
  std::uint64_t seed = 0;           // keys the kInflow random stream

  static ParcelPushConfig FromCase(const CaseParams& c);
};

// Running totals since construction (or the last set_state).
struct ParcelCounters {
  std::uint64_t parcels_in = 0;           // injected at the inlet
  std::uint64_t parcels_out_top = 0;      // removed at y > H
  std::uint64_t parcels_out_bottom = 0;   // removed at y < 0
  double mass_in_kg = 0;                  // solids mass injected [kg] (real particles)
  double mass_out_top_kg = 0;             // solids mass leaving at the top [kg]: Gs = this / (t A)
  double mass_out_bottom_kg = 0;          // solids mass leaving through the inlet [kg]
  std::uint64_t wall_impacts = 0;         // Eq. (30) rebounds
  std::uint64_t eps_bound_hits = 0;       // cell-steps where eps_g was raised to 1 - eps_s_max
  std::uint64_t eps_bound_hits_last = 0;  // the same, in the last deposition only
};

// State that a restart needs besides the parcels and the fields.
struct ParcelPushState {
  std::uint64_t next_id = 0;  // id of the next injected parcel (ids are never reused)
  double inflow_carry = 0;    // fractional parcel owed by the inflow accumulator, in [0, 1)
  ParcelCounters counters;
  // Axial momentum the real particles gave the side walls in their rebounds (Eq. 30-31), summed
  // since the start, per cell row of the rebound [kg m/s]; positive when the walls slowed upward
  // particles. Empty without side walls.
  std::vector<double> wall_impulse_y;
};

class ParcelPush {
 public:
  ParcelPush(const ParcelPushConfig& cfg, const Grid& grid, std::uint64_t next_id = 0);

  // One full parcel step of length dt [s] at step number `step` (keys the inflow randoms):
  // Move; DepositDrag (at the start-of-step positions, where the gas was sampled); Exchange
  // (outflow, inflow); DepositSolids (at the new positions). Reads fields.u, v, p, eps_g; writes
  // fields.drag_x, drag_y and eps_g. Call the four parts directly to interleave other work (the
  // DSMC collisions change velocities only, so DepositSolids may run before or after them).
  // Throws DivergenceError if a parcel state becomes non-finite.
  void Step(Parcels& parcels, GasFields& fields, double dt, std::uint64_t step, double time_s);

  // Eq. (27) gathers and Eq. (12)-(17) plus walls or wrap for every parcel. Each parcel's drag
  // impulse and coefficient are scattered, at its start position where the gas was sampled, into
  // per-chunk bands (DepositBands) that DepositDrag adds to the fields; the parcels may be
  // reordered or removed in between. Parcels keep their order.
  void Move(Parcels& parcels, const GasFields& fields, double dt, std::uint64_t step,
            double time_s);
  // Reverse Eq. (27) of the impulses recorded by the last Move: drag_x, drag_y = sum of
  // w J real_per_parcel / (V_cell dt) [N/m^3], and drag_coeff = sum of w K real_per_parcel / V_cell
  // [kg/(m^3 s)]. Zeroes the fields first; all zero without two-way coupling. The sums run over
  // fixed chunks of parcels (band_deposit.h).
  void DepositDrag(GasFields& fields, double dt);
  // Outflow at the top (and through the inlet), then inflow at the bottom (kRiser only).
  void Exchange(Parcels& parcels, double dt, std::uint64_t step);
  // Eq. (28)-(29) or slab solids fraction from the parcels' current positions, bounded below by
  // 1 - eps_s_max (counted). In fixed chunks of parcels (band_deposit.h).
  void DepositSolids(const Parcels& parcels, GasFields& fields);

  // Parcels per deposit chunk: a fixed number, never derived from the thread count, so that the
  // deposited sums are the same bits on any number of threads (band_deposit.h).
  static constexpr std::size_t kDepositChunk = kDepositChunkParcels;

  // Total drag impulse [N s] on the real particles in the last Move (x, y).
  double last_drag_impulse_x() const { return last_jx_total_; }
  double last_drag_impulse_y() const { return last_jy_total_; }

  const ParcelCounters& counters() const { return state_.counters; }
  const ParcelPushState& state() const { return state_; }
  void set_state(const ParcelPushState& s) { state_ = s; }
  const ParcelPushConfig& config() const { return cfg_; }

  double parcel_mass_kg() const { return parcel_mass_; }  // real mass of one parcel [kg]
  double cell_volume_m3() const { return cell_volume_; }  // dx dy depth (slab) or dx dy d_p

  // Lattices of the staggered fields under this boundary mode (interpolation.h).
  const Lattice& x_face_lattice() const { return lat_u_; }
  const Lattice& y_face_lattice() const { return lat_v_; }
  const Lattice& cell_lattice() const { return lat_c_; }
  const Lattice& y_face_gradient_lattice() const { return lat_gy_; }

  // Pressure gradient on the x-faces (dp/dx) and y-faces (dp/dy) by central differences of the
  // cell-centred p; boundary faces copy their neighbour (zero-gradient of grad p; exact for a
  // linear p), periodic faces wrap. Exposed for tests.
  void ComputePressureGradient(const GasFields& fields);
  const std::vector<double>& dpdx_faces() const { return dpdx_; }
  const std::vector<double>& dpdy_faces() const { return dpdy_; }

 private:
  struct MoveContext;  // the constants of one Move (parcel_push.cpp)
  MoveContext MakeMoveContext(const GasFields& fields, double dt) const;
  // Move for the parcels of deposit chunk c; adds its rebounds and non-finite parcels.
  void MoveChunk(Parcels& parcels, const MoveContext& mc, std::size_t c, std::uint64_t& impacts,
                 std::uint64_t& bad);
  // Walls or wrap for slot q of block b, then its new state into parcel k; returns the wall
  // rebounds and adds a non-finite parcel to bad.
  int StoreParcel(Parcels& parcels, const MoveContext& mc, std::size_t c, std::size_t k,
                  const ParcelBlock& b, int q, std::uint64_t& bad);
  // After the chunks: the wall impulses and drag totals in chunk order, the divergence check.
  void FinishMove(std::uint64_t impacts, std::uint64_t bad, bool deposited, std::uint64_t step,
                  double time_s);

  ParcelPushConfig cfg_;
  Grid grid_;
  Lattice lat_u_, lat_v_, lat_c_, lat_gy_;
  // Move's Eq. (27) gathers in packets for parcels inside the interior nodes of all four axes
  // (every axis has two nodes or more, and node indices fit an int).
  bool packet_gathers_ = false;
  GatherBackend gather_backend_ = GatherBackend::kPerParcel;
  double particle_mass_ = 0;  // one real particle [kg]
  double parcel_mass_ = 0;    // one parcel [kg]
  double cell_volume_ = 0;    // [m^3]
  double eps_g_min_ = 0.37;   // 1 - eps_s_max
  DennisSpinRates spin_;
  ParcelPushState state_;
  std::vector<double> dpdx_, dpdy_;  // face pressure gradients [Pa/m]
  // The last Move's drag deposit (drag_x, drag_y, drag_coeff per chunk; DepositDrag adds them up)
  // and its per-chunk drag impulse sums (x, y) in parcel order.
  DepositBands drag_bands_;
  bool drag_deposited_ = false;
  std::vector<double> chunk_jx_, chunk_jy_;
  // Per chunk, the rebounds of the last Move: (cell row, v before - v after of one real particle),
  // added to state_.wall_impulse_y in chunk order.
  std::vector<std::vector<std::pair<std::uint32_t, double>>> chunk_wall_;
  DepositBands solids_bands_;         // DepositSolids' chunks
  std::vector<double> solids_count_;  // scratch: real particles per cell
  double last_jx_total_ = 0, last_jy_total_ = 0;
};

}  // namespace riser::solver
