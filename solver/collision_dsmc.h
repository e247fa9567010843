// DSMC collisions of parcels (Sec. 2 of the seed paper, Eq. 1-5, with the collision dynamics of
// Eq. 18-26): the driver that sorts the parcels into cells and sub-cells, evaluates the cell's
// number density and radial distribution function, applies the validity guard by sub-cycling,
// and runs the modified Nanbu (collision_nanbu.cpp) or Bird's NTC (collision_ntc.cpp) scheme on
// each collision group. docs/dsmc.md describes the algorithm and its normalisations.
//
// Normalisation of Eq. (2). For cell c with N_c parcels, n_c = NumberDensity(eps_s,c) is the
// real-particle number density from porosity.h (slab or monolayer reading) and the partners of a
// parcel are the real particles of the OTHER parcels of the cell, density n_c (N_c - 1) / N_c.
// The partner is searched in the parcel's collision group (its sub-cell; a sub-cell holding a
// single parcel is merged with the next occupied sub-cell of the cell), of N_p parcels, with
//   P_ik = n_c (N_c - 1) / N_c  pi d^2 g0 |v_i - v_k| dt / (N_p - 1),
// so that P_i = sum_k P_ik = n_c (N_c - 1) / N_c pi d^2 g0 <|g|>_group dt: the expected rate is
// n pi d^2 g0 <|g|> whatever the sub-cell count (with one sub-cell per cell this is exactly the
// printed Eq. 2, n / N with N = N_c, since candidate k = i has P_ii = 0). With uniformly placed
// parcels the mean over parcels of (N_c - 1) n_c / N_c is n (1 - 1/M) for M parcels in the box.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "solver/case_params.h"
#include "solver/cell_sort.h"
#include "solver/collision_hard_sphere.h"
#include "solver/collision_schemes.h"
#include "solver/grid.h"
#include "solver/parcels.h"

namespace riser::solver {

// How the cell sort is applied: permute the parcel arrays (they stay nearly sorted from step to
// step) or keep them in place and gather through the order array.
enum class SortMode { kPermuteParcels, kIndexOnly };

struct DsmcSettings {
  double probability_bound = 0.5;  // guard: largest P_i of a cell per (sub-)step [-]
  double g0_max = 100.0;           // cell eps_s is clamped where Eq. (3) would exceed this [-]
  SortMode sort_mode = SortMode::kPermuteParcels;
  int max_substeps = 100000;    // more sub-steps in one cell-step: DivergenceError
  double inertia_factor = 0.1;  // I = inertia_factor m d^2 (solid sphere; Eq. 20 prints 1/4)
  // false: one collision step per cell whatever the guard's bound (the bound is still evaluated
  // and reported in max_guard_probability). Nanbu then clips N_p P_ik at 1 and under-counts once
  // N_p P > 1 (docs/stability.md); only the stability map, its tests and a case with
  // models.unguarded_stability_study (the constructor then clears it) switch it off.
  bool subcycling = true;
  // Modified Nanbu: after each sub-step restore every collision group's momentum exactly and set
  // its internal translational energy to the start value plus half the pair energy changes of its
  // collisions (collision_nanbu.cpp). false: the printed one-sided scheme, whose group momentum
  // random-walks and drains the groups' internal temperature in dense gas (docs/dsmc.md); only the
  // tests that measure that switch it off.
  bool nanbu_group_conservation = true;
};

// Per-cell counters of the last step (index = grid cell), for binning Fig. 13 later.
struct DsmcCellCounters {
  std::vector<std::uint32_t> parcel_collisions;  // parcels whose velocity a collision changed
  std::vector<double> parcel_collisions_g0_one;  // parcel_collisions / g0: the count with g0 = 1
  std::vector<double> g0;                        // g0 used (1 when the switch is off)
  std::vector<double> eps_s;                     // solids fraction of the cell (unclamped)
  std::vector<std::uint32_t> substeps;           // collision sub-steps (1: no sub-cycling)
};

// Cumulative counters since construction (or ResetTotals).
struct DsmcTotals {
  std::uint64_t steps = 0;
  std::uint64_t collision_events = 0;       // Nanbu: one per accepted parcel; NTC: one per pair
  std::uint64_t parcel_collisions = 0;      // parcel velocity updates (NTC: 2 per event)
  double parcel_collisions_g0_one = 0;      // sum over cells of parcel_collisions / g0
  std::uint64_t sticking = 0;               // events in the sticking regime
  std::uint64_t sliding = 0;                // events in the sliding regime
  std::uint64_t active_cell_steps = 0;      // cell-steps with at least two parcels
  std::uint64_t subcycled_cell_steps = 0;   // cell-steps that needed more than one sub-step
  std::uint64_t substeps = 0;               // sub-steps over all active cell-steps
  std::uint64_t max_substeps = 0;           // largest sub-step count of one cell-step
  std::uint64_t g0_clamped_cell_steps = 0;  // cell-steps whose eps_s was clamped for g0
  std::uint64_t ntc_bound_exceeded = 0;     // NTC pairs with |g| above the group bound (clipped)
  double max_guard_probability = 0;         // largest bound on P_i used in a (sub-)step
  std::uint64_t unguarded_cell_steps = 0;   // subcycling off: cell-steps the guard would split
};

class DsmcCollisions {
 public:
  // Parcel count from which CollideSorted spreads the cells over the OpenMP threads.
  static constexpr std::size_t kParallelCollideMinParcels = 8192;

  DsmcCollisions(const CaseParams& params, const Grid& grid, DsmcSettings settings = {});

  // Step 4 of a solver step: Sort then CollideSorted. step keys the random numbers.
  void Step(Parcels& parcels, double dt_s, std::uint64_t step);
  // Counting sort into cells and sub-cells; permutes the parcels in kPermuteParcels mode.
  void Sort(Parcels& parcels);
  // Collisions of every cell over dt_s (OpenMP over cells); parcels must be as Sort left them.
  void CollideSorted(Parcels& parcels, double dt_s, std::uint64_t step);

  const CellSort& sort() const { return sort_; }
  const DsmcCellCounters& cell_counters() const { return cells_; }
  const DsmcTotals& totals() const { return totals_; }
  void ResetTotals() { totals_ = DsmcTotals{}; }
  void set_totals(const DsmcTotals& totals) { totals_ = totals; }  // restart
  const HardSphereModel& model() const { return model_; }

 private:
  // One cell-step's outcome, reduced in cell order by ReduceCellTallies.
  struct CellTally {
    std::uint64_t events = 0;
    std::uint64_t parcel_collisions = 0;
    std::uint64_t sticking = 0;
    std::uint64_t sliding = 0;
    std::uint64_t substeps = 0;
    std::uint64_t ntc_bound_exceeded = 0;
    double max_guard_probability = 0;
    bool clamped = false;    // eps_s of the cell's count above the g0 clamp (evaluated cells)
    bool unguarded = false;  // the guard asked for sub-steps but sub-cycling is off
    bool failed = false;
    void Add(const SubstepTally& st) {
      events += st.events;
      parcel_collisions += st.parcel_collisions;
      sticking += st.sticking;
      sliding += st.sliding;
      ntc_bound_exceeded += st.ntc_bound_exceeded;
    }
  };
  // Eq. (2)-(3) of a cell depend on its parcel count only: its eps_s, g0 (eps_s clamped below
  // packing, and whether it was), and the partner rate n_c (N_c - 1) / N_c pi d^2 g0 [1/m].
  struct CountState {
    double eps_s = 0;
    double g0 = 1;
    double rate = 0;
    bool clamped = false;
  };

  // Nanbu: fills first_draws() with every parcel's partner draw of sub-step 0.
  void DrawFirstPartnerDraws(const Parcels& parcels, std::uint64_t step, int threads);
  // CollideCell on every cell (OpenMP over cells), into tally_.
  void CollideCells(Parcels& parcels, double dt_s, std::uint64_t step, bool active, int threads);
  // One cell over dt_s: GatherCell, BuildCollisionGroups, RunGuardedSubsteps, then ScatterCell
  // when the cell was gathered. cell is the calling thread's scratch.
  CellTally CollideCell(std::size_t c, Parcels& parcels, double dt_s, std::uint64_t step,
                        CellParcels& cell) const;
  // The guard's sub-steps of a gathered cell with its groups built, at the cell's partner rate
  // [1/m]. false when a bound was not finite (tally.failed is then set and substeps left 0).
  bool RunGuardedSubsteps(CellParcels& cell, double rate, double dt_s, std::uint64_t step,
                          CellTally& tally) const;
  // tally_ into cells_ and totals_, in cell order; throws DivergenceError for a failed cell.
  void ReduceCellTallies(std::uint64_t step);
  void RecordCellCounters(std::size_t c, const CellTally& t);
  void AddToTotals(const CellTally& t, double parcel_collisions_g0_one);
  // Extends by_count_ to counts 0 .. max_count (serially, before the parallel cell loop).
  void ExtendCountTable(std::size_t max_count);

  CaseParams params_;
  Grid grid_;
  DsmcSettings settings_;
  HardSphereModel model_;
  CellSort sort_;
  // ApplyToParcels' buffers (kPermuteParcels), free between two sorts (PermuteBuffers).
  PermuteBuffers permute_;
  DsmcCellCounters cells_;
  DsmcTotals totals_;
  std::vector<CellTally> tally_;
  std::vector<CellParcels> work_;  // per-thread scratch of one cell
  // Nanbu: the partner draw of every parcel (in parcel order) for sub-step 0 of this step, drawn
  // in one pass before the cells by DrawFirstPartnerDraws (PartnerRng::UniformBatch on long
  // batches), which also checks every id and the step against the generator's counter. They
  // live in a permutation buffer, which is free then: the draws are live from
  // DrawFirstPartnerDraws to the end of CollideSorted, the buffers only within ApplyToParcels.
  std::vector<double>& first_draws() { return permute_.second; }
  const std::vector<double>& first_draws() const { return permute_.second; }
  double eps_clamp_ = 0;              // eps_s_max (1 - 1 / g0_max)^3
  std::vector<CountState> by_count_;  // CountState of a cell of N_c parcels, index N_c
};

}  // namespace riser::solver
