// Internal interface between the DSMC driver (collision_dsmc.cpp) and the two collision schemes
// (collision_nanbu.cpp, collision_ntc.cpp): one sub-step of one cell, on the cell's parcels as
// contiguous arrays split into collision groups.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "solver/collision_hard_sphere.h"
#include "solver/rng.h"

namespace riser::solver {

// A Nanbu velocity change, applied after the group's collisions (the partners read the old state).
struct NanbuUpdate {
  std::size_t slot;  // local slot of the parcel in its cell [-]
  double du;         // x velocity change [m/s]
  double dv;         // y velocity change [m/s]
  double domega;     // spin change [rad/s]
};

// One cell's parcels in sort order and its collision groups: the driver's per-thread scratch
// (DsmcCollisions::CollideCell), reused cell after cell so that its vectors keep their capacity.
// u, v, omega and id point into the parcel arrays when they are stored sorted (kPermuteParcels),
// else into the gathered_* copies, which the driver writes back after the cell (kIndexOnly).
struct CellParcels {
  // The cell's parcels, local slots 0 .. n-1.
  double* u = nullptr;                // x velocity [m/s]
  double* v = nullptr;                // y velocity [m/s]
  double* omega = nullptr;            // spin about z [rad/s]
  const std::uint64_t* id = nullptr;  // parcel ids, the keys of the random numbers [-]
  std::size_t n = 0;                  // parcels in the cell, N_c [-]
  // Nanbu: the partner draws R in [0, 1) of the step's first sub-step, one per slot (null: NTC).
  const double* first_draws = nullptr;

  // kIndexOnly: the cell's parcels copied through the sort's order array, in slot order.
  std::vector<double> gathered_u;            // [m/s]
  std::vector<double> gathered_v;            // [m/s]
  std::vector<double> gathered_omega;        // [rad/s]
  std::vector<std::uint64_t> gathered_id;    // [-]
  std::vector<double> gathered_first_draws;  // Nanbu: first_draws in slot order [-]

  // Collision group g holds the local slots [group_begin[g], group_begin[g + 1]).
  std::vector<std::size_t> group_begin;  // groups() + 1 entries, the last one n [-]
  std::vector<std::uint64_t> group_key;  // global sub-cell key of the group's first sub-cell [-]
  std::vector<double> group_gmax;        // bound c1 + c2 on |v_i - v_k| within the group [m/s]
  std::size_t groups() const { return group_begin.size() - 1; }

  // Scheme scratch of one sub-step.
  std::vector<NanbuUpdate> updates;   // Nanbu: the sub-step's velocity changes, group by group
  std::vector<double> substep_draws;  // Nanbu: partner draws R of a later sub-step, per slot [-]
};

struct SubstepInput {
  const HardSphereModel* model = nullptr;
  double rate_dt = 0;         // n_c (N_c - 1) / N_c pi d^2 g0 dt_sub: P_i per unit <|g|> [s/m]
  std::uint64_t step = 0;     // solver step (RNG counter)
  std::uint64_t substep = 0;  // sub-step within this cell-step (RNG draw)
  const PartnerRng* partner = nullptr;  // Nanbu's partner draws
  // Nanbu: the partner draws of the cell's slots for this sub-step, drawn beforehand (sub-step 0),
  // or null: NanbuSubstep draws them.
  const double* draws = nullptr;
  const CounterRng* normal = nullptr;     // kCollisionNormal
  const CounterRng* selection = nullptr;  // kNtcSelection (NTC)
  // Nanbu: restore each group's momentum and its expected energy after the sub-step
  // (DsmcSettings::nanbu_group_conservation, collision_nanbu.cpp).
  bool group_conservation = true;
};

struct SubstepTally {
  std::uint64_t events = 0;
  std::uint64_t parcel_collisions = 0;
  std::uint64_t sticking = 0;
  std::uint64_t sliding = 0;
  std::uint64_t ntc_bound_exceeded = 0;
};

// Eq. (4)-(5), modified Nanbu: for each parcel i one R, candidate k = int(R N_p) + 1 of its group,
// collision if R > k / N_p - P_ki; only i's collision is computed, from the sub-step's starting
// velocities. With in.group_conservation the group's momentum is then restored exactly and its
// internal translational energy set to its expected value (docs/dsmc.md).
SubstepTally NanbuSubstep(CellParcels& cell, const SubstepInput& in);

// Bird's no-time-counter scheme on each group: 1/2 N_p rate_dt gmax selections (stochastically
// rounded), pair accepted with |g| / gmax; both partners change, sequentially.
SubstepTally NtcSubstep(CellParcels& cell, const SubstepInput& in);

inline void Tally(SubstepTally& t, ContactRegime r) {
  if (r == ContactRegime::kSticking) ++t.sticking;
  if (r == ContactRegime::kSliding) ++t.sliding;
}

}  // namespace riser::solver
