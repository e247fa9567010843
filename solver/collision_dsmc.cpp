#include "solver/collision_dsmc.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "solver/collision_schemes.h"
#include "solver/errors.h"
#include "solver/group_bound.h"
#include "solver/porosity.h"
#include "solver/radial_distribution.h"
#include "solver/rng.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {

DsmcCollisions::DsmcCollisions(const CaseParams& params, const Grid& grid, DsmcSettings settings)
    : params_(params),
      grid_(grid),
      settings_(settings),  // models.unguarded_stability_study: no sub-cycling (below)
      sort_(grid, params.subcells_x, params.subcells_y) {
  // A stability study of the case (models.unguarded_stability_study) measures the scheme without
  // its guard: one collision step per cell whatever N_p P (the bound is still reported).
  if (params.models.unguarded_stability_study) settings_.subcycling = false;
  model_.e = params.e_pp;
  model_.mu_f = params.mu_f;
  model_.beta0 = params.beta0;
  model_.radius_m = 0.5 * params.d_p;
  model_.inertia_factor = settings.inertia_factor;
  model_.rotation = params.models.rotation;
  const std::size_t n = grid.cells();
  cells_.parcel_collisions.assign(n, 0);
  cells_.parcel_collisions_g0_one.assign(n, 0.0);
  cells_.g0.assign(n, 1.0);
  cells_.eps_s.assign(n, 0.0);
  cells_.substeps.assign(n, 0);
  tally_.resize(n);
  const double r = 1.0 - 1.0 / settings.g0_max;
  eps_clamp_ = params.eps_s_max * r * r * r;
}

void DsmcCollisions::Step(Parcels& parcels, double dt_s, std::uint64_t step) {
  Sort(parcels);
  CollideSorted(parcels, dt_s, step);
}

void DsmcCollisions::Sort(Parcels& parcels) {
  sort_.Sort(parcels);
  if (settings_.sort_mode == SortMode::kPermuteParcels) sort_.ApplyToParcels(parcels, permute_);
}

namespace {

// Gathers the sorted slots [begin, begin + count) of one cell into `cell` as contiguous arrays: in
// place when the parcels are stored sorted (order null), else copied through the order array
// (ScatterCell writes them back). all_first_draws (Nanbu, else null) holds the partner draws of
// sub-step 0 in parcel order; cell.first_draws gets them in slot order.
void GatherCell(Parcels& p, const std::uint32_t* order, std::size_t begin, std::size_t count,
                const double* all_first_draws, CellParcels& cell) {
  cell.n = count;
  cell.first_draws = nullptr;
  if (!order) {
    cell.u = p.u.data() + begin;
    cell.v = p.v.data() + begin;
    cell.omega = p.omega.data() + begin;
    cell.id = p.id.data() + begin;
    if (all_first_draws) cell.first_draws = all_first_draws + begin;
    return;
  }
  cell.gathered_u.resize(count);
  cell.gathered_v.resize(count);
  cell.gathered_omega.resize(count);
  cell.gathered_id.resize(count);
  for (std::size_t l = 0; l < count; ++l) {
    const std::size_t k = order[begin + l];
    cell.gathered_u[l] = p.u[k];
    cell.gathered_v[l] = p.v[k];
    cell.gathered_omega[l] = p.omega[k];
    cell.gathered_id[l] = p.id[k];
  }
  if (all_first_draws) {
    cell.gathered_first_draws.resize(count);
    for (std::size_t l = 0; l < count; ++l) {
      cell.gathered_first_draws[l] = all_first_draws[order[begin + l]];
    }
    cell.first_draws = cell.gathered_first_draws.data();
  }
  cell.u = cell.gathered_u.data();
  cell.v = cell.gathered_v.data();
  cell.omega = cell.gathered_omega.data();
  cell.id = cell.gathered_id.data();
}

// Writes a gathered cell's velocities and spins back through the order array (GatherCell).
void ScatterCell(const CellParcels& cell, const std::uint32_t* order, std::size_t begin,
                 Parcels& p) {
  for (std::size_t l = 0; l < cell.n; ++l) {
    const std::size_t k = order[begin + l];
    p.u[k] = cell.u[l];
    p.v[k] = cell.v[l];
    p.omega[k] = cell.omega[l];
  }
}

// The collision groups of cell c, whose sorted slots start at `begin`: its sub-cells in sort
// order, a group closed once it holds two parcels, a trailing single parcel joining the last
// group. So every group of a cell of two parcels or more has N_p >= 2.
void BuildCollisionGroups(const CellSort& sort, std::size_t c, std::size_t begin,
                          CellParcels& cell) {
  const int s_per_cell = sort.subcells_per_cell();
  const auto& off = sort.offsets();
  cell.group_begin.clear();
  cell.group_key.clear();
  std::size_t open_begin = 0;
  std::uint64_t open_key = 0;
  bool open = false;
  for (int s = 0; s < s_per_cell; ++s) {
    const std::size_t key = c * s_per_cell + s;
    const std::size_t sb = off[key] - begin;
    const std::size_t se = off[key + 1] - begin;
    if (se == sb) continue;
    if (!open) {
      open = true;
      open_begin = sb;
      open_key = key;
    }
    if (se - open_begin >= 2) {
      cell.group_begin.push_back(open_begin);
      cell.group_key.push_back(open_key);
      open = false;
    }
  }
  // Unreachable with two parcels or more (they close a group); it keeps groups() >= 1.
  if (open && cell.group_begin.empty()) {
    cell.group_begin.push_back(open_begin);
    cell.group_key.push_back(open_key);
  }
  cell.group_begin.push_back(cell.n);  // a trailing single parcel extends the last group
  cell.group_gmax.assign(cell.groups(), 0.0);
}

// The guard's bounds over a cell's groups: per unit rate dt [m/s] as BoundCellGroups returns
// them, probabilities [-] once RunGuardedSubsteps has scaled them by rate dt_rem.
struct CellGuardBound {
  double need = 0;     // largest of P_max / probability_bound and (Nanbu) N_p P_ik: sub-steps
  double p_bound = 0;  // largest bound on max_i P_i
};

// Bounds every group of the cell from its current velocities (BoundGroup, group_bound.h), stores
// each group's gmax for NTC, and folds the bounds in group order. Groups are bounded two at a time
// where both hold two parcels or more (BoundGroupPair, which gives BoundGroup's bits).
CellGuardBound BoundCellGroups(CellParcels& cell, double probability_bound, bool nanbu) {
  CellGuardBound out;
  const std::size_t n_groups = cell.groups();
  const std::size_t* gb_at = cell.group_begin.data();
  for (std::size_t g = 0; g < n_groups;) {
    GroupBound gb[2];
    const bool two =
        g + 1 < n_groups && gb_at[g + 1] - gb_at[g] >= 2 && gb_at[g + 2] - gb_at[g + 1] >= 2;
    if (two) {
      BoundGroupPair(cell.u, cell.v, gb_at[g], gb_at[g + 1], gb_at[g + 1], gb_at[g + 2], gb[0],
                     gb[1]);
    } else {
      gb[0] = BoundGroup(cell.u, cell.v, gb_at[g], gb_at[g + 1]);
    }
    const std::size_t m = two ? 2 : 1;
    for (std::size_t j = 0; j < m; ++j, ++g) {
      cell.group_gmax[g] = gb[j].gmax;
      out.p_bound = std::max(out.p_bound, gb[j].p_max_per_rate);
      out.need = std::max(out.need, gb[j].p_max_per_rate / probability_bound);
      if (nanbu) out.need = std::max(out.need, gb[j].pair_per_rate);
    }
  }
  return out;
}

// The largest parcel count of the first n_cells cells of the sort.
std::size_t LargestCellCount(const CellSort& sort, std::size_t n_cells) {
  std::size_t max_count = 0;
  for (std::size_t c = 0; c < n_cells; ++c) {
    max_count = std::max(max_count, sort.cell_end(c) - sort.cell_begin(c));
  }
  return max_count;
}

}  // namespace

DsmcCollisions::CellTally DsmcCollisions::CollideCell(std::size_t c, Parcels& p, double dt_s,
                                                      std::uint64_t step, CellParcels& cell) const {
  CellTally tally;
  const std::size_t begin = sort_.cell_begin(c);
  const std::size_t count = sort_.cell_end(c) - begin;
  if (count < 2) return tally;
  // Nanbu's partner draws of sub-step 0 were drawn for all parcels by DrawFirstPartnerDraws
  // (CollideSorted runs this only when collisions are active).
  const bool nanbu = params_.models.collisions == CollisionScheme::kModifiedNanbu;
  const std::uint32_t* order = sort_.order_is_identity() ? nullptr : sort_.order().data();
  GatherCell(p, order, begin, count, nanbu ? first_draws().data() : nullptr, cell);
  BuildCollisionGroups(sort_, c, begin, cell);
  const CountState& cs = by_count_[count];  // Eq. (2)-(3) of the cell (ExtendCountTable)
  tally.clamped = cs.clamped;
  // A bound that is not finite fails the step (DivergenceError); the cell is not written back.
  if (!RunGuardedSubsteps(cell, cs.rate, dt_s, step, tally)) return tally;
  if (order) ScatterCell(cell, order, begin, p);
  return tally;
}

// Validity guard: before each sub-step, bound max_i P_i over the remaining time, split that time
// into n_sub = ceil(bound / probability_bound) equal parts (Nanbu also needs N_p P_ik <= 1), run
// the scheme over one part and plan again from the new velocities. Every sub-step so satisfies
// max_i P_i <= probability_bound from its own starting state.
bool DsmcCollisions::RunGuardedSubsteps(CellParcels& cell, double rate, double dt_s,
                                        std::uint64_t step, CellTally& tally) const {
  const bool nanbu = params_.models.collisions == CollisionScheme::kModifiedNanbu;
  const PartnerRng partner(params_.seed);
  const CounterRng normal(params_.seed, RngPurpose::kCollisionNormal);
  const CounterRng selection(params_.seed, RngPurpose::kNtcSelection);
  SubstepInput in;
  in.model = &model_;
  in.step = step;
  in.partner = &partner;
  in.normal = &normal;
  in.selection = &selection;
  in.group_conservation = settings_.nanbu_group_conservation;
  double dt_rem = dt_s;
  std::uint64_t sub = 0;
  for (;;) {
    CellGuardBound bound = BoundCellGroups(cell, settings_.probability_bound, nanbu);
    bound.need *= rate * dt_rem;
    bound.p_bound *= rate * dt_rem;
    if (!std::isfinite(bound.need)) {
      tally.failed = true;
      return false;
    }
    const bool split = bound.need > 1.0;
    if (split && !settings_.subcycling) tally.unguarded = true;
    const double n_sub = split && settings_.subcycling ? std::ceil(bound.need) : 1.0;
    const double dt_sub = n_sub > 1.0 ? dt_rem / n_sub : dt_rem;
    tally.max_guard_probability = std::max(tally.max_guard_probability, bound.p_bound / n_sub);
    in.rate_dt = rate * dt_sub;
    in.substep = sub;
    in.draws = sub == 0 ? cell.first_draws : nullptr;
    tally.Add(nanbu ? NanbuSubstep(cell, in) : NtcSubstep(cell, in));
    ++sub;
    if (n_sub == 1.0) break;
    dt_rem -= dt_sub;
    if (sub >= static_cast<std::uint64_t>(settings_.max_substeps)) {
      tally.failed = true;
      break;
    }
  }
  tally.substeps = sub;
  return true;
}

void DsmcCollisions::ExtendCountTable(std::size_t max_count) {
  // Eq. (2)-(3): number density from porosity.h, g0 with eps_s clamped below packing (counted),
  // and the partner density n_c (N_c - 1) / N_c. A cell's values depend on its parcel count only,
  // so they (and the cube root of Eq. 3) are computed once per count, not once per cell-step.
  const double area = grid_.dx() * grid_.dy();
  for (std::size_t nc = by_count_.size(); nc <= max_count; ++nc) {
    const double ncd = static_cast<double>(nc);
    CountState cs;
    cs.eps_s = SolidsFractionOfCell(ncd * params_.real_per_parcel, area, params_.d_p,
                                    params_.depth_model, params_.depth_m);
    if (params_.models.radial_distribution) {
      cs.clamped = cs.eps_s > eps_clamp_;
      cs.g0 = RadialDistributionG0(std::min(cs.eps_s, eps_clamp_), params_.eps_s_max);
    }
    // Used from N_c = 2 on (a cell of fewer parcels has no partners).
    const double n_partner = nc >= 2 ? NumberDensity(cs.eps_s, params_.d_p) * (ncd - 1.0) / ncd : 0;
    cs.rate = n_partner * std::numbers::pi * params_.d_p * params_.d_p * cs.g0;
    by_count_.push_back(cs);
  }
}

void DsmcCollisions::CollideSorted(Parcels& parcels, double dt_s, std::uint64_t step) {
  ExtendCountTable(LargestCellCount(sort_, grid_.cells()));
  ++totals_.steps;
  const bool active = params_.models.collisions != CollisionScheme::kNone && dt_s > 0.0;
#ifdef _OPENMP
  const int threads = omp_get_max_threads();
#else
  const int threads = 1;
#endif
  if (work_.size() < static_cast<std::size_t>(threads)) work_.resize(threads);
  if (active && params_.models.collisions == CollisionScheme::kModifiedNanbu) {
    DrawFirstPartnerDraws(parcels, step, threads);
  }
  CollideCells(parcels, dt_s, step, active, threads);
  ReduceCellTallies(step);
}

// Nanbu: every parcel's partner draw of sub-step 0 in one pass, in long batches, because a
// cell's own batch would end in a scalar tail (docs/performance.md). Pure functions of (seed,
// step, id): the thread count changes no value. Throws std::range_error when an id or the step
// is outside the generator's counter.
void DsmcCollisions::DrawFirstPartnerDraws(const Parcels& parcels, std::uint64_t step,
                                           int threads) {
  const std::size_t n = parcels.size();
  // Every draw is written below: a resize to the same size writes nothing.
  std::vector<double>& draws = first_draws();
  ResizeParcelArray(draws, n);
  const PartnerRng partner(params_.seed);
  constexpr std::size_t kChunk = 4096;
  const std::ptrdiff_t chunks = static_cast<std::ptrdiff_t>((n + kChunk - 1) / kChunk);
  bool in_range = true;
#pragma omp parallel for schedule(static) num_threads(threads) reduction(&& : in_range) \
    if (n >= kParallelCollideMinParcels)
  for (std::ptrdiff_t k = 0; k < chunks; ++k) {
    const std::size_t b = static_cast<std::size_t>(k) * kChunk;
    const std::size_t e = std::min(n, b + kChunk);
    in_range =
        partner.UniformBatch(step, 0, parcels.id.data() + b, e - b, draws.data() + b) && in_range;
  }
  if (!in_range) {
    std::ostringstream os;
    os << "DSMC collisions at step " << step
       << ": a parcel id or the step is not below 2^48, the range of the Nanbu partner "
          "generator's counter (PartnerRng in solver/rng.h); its draws would repeat";
    throw std::range_error(os.str());
  }
}

// Every cell's collisions into tally_ (an empty tally when not active). Few parcels: one thread,
// because a parallel region over thousands of nearly empty cells costs more than it saves. Each
// cell's outcome depends only on its parcels and the counter-based random numbers, so the thread
// count changes no result.
void DsmcCollisions::CollideCells(Parcels& parcels, double dt_s, std::uint64_t step, bool active,
                                  int threads) {
  const std::size_t n_cells = grid_.cells();
#pragma omp parallel for schedule(dynamic, 16) \
    num_threads(threads) if (parcels.size() >= kParallelCollideMinParcels)
  for (std::size_t c = 0; c < n_cells; ++c) {
#ifdef _OPENMP
    CellParcels& w = work_[omp_get_thread_num()];
#else
    CellParcels& w = work_[0];
#endif
    tally_[c] = active ? CollideCell(c, parcels, dt_s, step, w) : CellTally{};
  }
}

// Serial reduction in cell order, so the sums are the same for any thread count. A failed cell
// throws DivergenceError (cells before it are already counted).
void DsmcCollisions::ReduceCellTallies(std::uint64_t step) {
  const std::size_t n_cells = grid_.cells();
  for (std::size_t c = 0; c < n_cells; ++c) {
    const CellTally& t = tally_[c];
    if (t.failed) {
      std::ostringstream os;
      os << "DSMC collisions in cell " << c << ": collision probability not finite or more than "
         << settings_.max_substeps << " sub-steps needed";
      throw DivergenceError(os.str(), step, 0.0);
    }
    RecordCellCounters(c, t);
    AddToTotals(t, cells_.parcel_collisions_g0_one[c]);
  }
}

// The cell's counters of this step; eps_s and g0 from its count whether it was evaluated or not
// (fewer than two parcels, or no collisions).
void DsmcCollisions::RecordCellCounters(std::size_t c, const CellTally& t) {
  const std::size_t nc = sort_.cell_end(c) - sort_.cell_begin(c);
  const double g0 = by_count_[nc].g0;
  cells_.eps_s[c] = by_count_[nc].eps_s;
  cells_.g0[c] = g0;
  cells_.parcel_collisions[c] = static_cast<std::uint32_t>(t.parcel_collisions);
  cells_.parcel_collisions_g0_one[c] = static_cast<double>(t.parcel_collisions) / g0;
  cells_.substeps[c] = static_cast<std::uint32_t>(t.substeps);
}

void DsmcCollisions::AddToTotals(const CellTally& t, double parcel_collisions_g0_one) {
  totals_.collision_events += t.events;
  totals_.parcel_collisions += t.parcel_collisions;
  totals_.parcel_collisions_g0_one += parcel_collisions_g0_one;
  totals_.sticking += t.sticking;
  totals_.sliding += t.sliding;
  totals_.ntc_bound_exceeded += t.ntc_bound_exceeded;
  if (t.substeps > 0) ++totals_.active_cell_steps;
  if (t.substeps > 1) ++totals_.subcycled_cell_steps;
  totals_.substeps += t.substeps;
  totals_.max_substeps = std::max<std::uint64_t>(totals_.max_substeps, t.substeps);
  if (t.clamped) ++totals_.g0_clamped_cell_steps;
  if (t.unguarded) ++totals_.unguarded_cell_steps;
  totals_.max_guard_probability = std::max(totals_.max_guard_probability, t.max_guard_probability);
}

}  // namespace riser::solver
