#include "solver/riser_simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "solver/stopwatch.h"

namespace riser::solver {
namespace {

// max |q_k|, NaNs skipped (Eigen's PropagateNumbers; NaN only if every q_k is), 0 for none. Every
// max is exact, so Eigen's packet order changes no bit.
double LargestAbs(const std::vector<double>& q) {
  if (q.empty()) return 0.0;
  return Eigen::Map<const Eigen::ArrayXd>(q.data(), static_cast<Eigen::Index>(q.size()))
      .abs()
      .maxCoeff<Eigen::PropagateNumbers>();
}

}  // namespace

Grid GridOfCase(const CaseParams& p) {
  Grid g;
  g.nx = p.nx;
  g.ny = p.ny;
  g.width_m = p.width_m;
  g.height_m = p.height_m;
  g.periodic_x = g.periodic_y = p.scene == Scene::kPeriodicBox;
  return g;
}

RiserSimulation::RiserSimulation(const CaseParams& params)
    : params_(params),
      grid_(GridOfCase(params)),
      fields_(grid_),
      gas_(params_, fields_),
      push_(ParcelPushConfig::FromCase(params_), grid_),
      dsmc_(params_, grid_),
      clear_gas_(grid_.cells(), 1.0) {
  // Initially gas and particles are at rest and the riser is empty (Sec. 3.6); the hydrostatic
  // pressure of the gas column is the gas solver's to build in its first steps. The parcel arrays
  // are reserved for the parcels that the inflow would hold in the riser if they rose with the
  // superficial gas velocity. Parcels that rise slower (those of the demo do) are more; beyond the
  // reservation the arrays grow by a quarter at a time (GrownParcelCapacity), so a loaded riser
  // holds at most about a quarter more capacity than parcels.
  const auto expected =
      static_cast<std::size_t>(std::min(5e7, params_.inflow_parcels_per_s * params_.height_m /
                                                 std::max(0.1, params_.superficial_velocity)));
  parcels_.reserve(expected);
}

double RiserSimulation::NextDt() const {
  double dt = params_.models.gas_solve ? gas_.CaseDt() : params_.fixed_dt_s;
  if (params_.adaptive_dt) {
    // vmax is expressed as a vertical speed: |u| is scaled by dy/dx so one bound covers both.
    // The scaling |u| / dx * dy is monotone (each rounding is), so the largest scaled |u| is the
    // scaled largest |u|: one division rather than one per parcel. NaN speeds are skipped, as
    // std::max(vmax, NaN) skips them (the step reports the parcel).
    double vmax = params_.inlet_velocity;
    vmax = std::max(vmax, LargestAbs(parcels_.u) / grid_.dx() * grid_.dy());
    vmax = std::max(vmax, LargestAbs(parcels_.v));
    if (vmax > 0) dt = std::min(dt, params_.cfl * grid_.dy() / vmax);
    dt = std::max(dt, params_.dt_min_s);
  }
  return dt;
}

void RiserSimulation::Step(double dt) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  // 1. Gas with the drag source and void fraction of the last particle step. Without two-way
  // coupling the gas does not see the particles at all: it is solved with eps_g = 1 (the drag
  // source is zero then), while the parcels keep feeling the deposited void fraction.
  if (params_.models.gas_solve) {
    if (params_.models.two_way_coupling) {
      gas_.Step(dt, step_, time_s_);
    } else {
      std::swap(fields_.eps_g, clear_gas_);
      gas_.Step(dt, step_, time_s_);
      std::swap(fields_.eps_g, clear_gas_);
    }
  }
  const auto t1 = clock::now();
  // 2-3. Gather the gas to the parcels and move them; the drag reaction is deposited from the
  // start-of-step positions where the gas was sampled, before any parcel is reordered or removed.
  push_.Move(parcels_, fields_, dt, step_, time_s_);
  const auto t2 = clock::now();
  push_.DepositDrag(fields_, dt);
  const auto t3 = clock::now();
  push_.Exchange(parcels_, dt, step_);
  const auto t4 = clock::now();
  // 4. Cell sort and DSMC collisions (velocities only).
  if (collisions_on()) dsmc_.Sort(parcels_);
  const auto t4s = clock::now();
  if (collisions_on()) dsmc_.CollideSorted(parcels_, dt, step_);
  const auto t5 = clock::now();
  // 5. Solids fraction at the new positions, for the next gas step.
  push_.DepositSolids(parcels_, fields_);
  const auto t6 = clock::now();

  timings_.gas_s += Seconds(t0, t1);
  timings_.push_s += Seconds(t1, t2) + Seconds(t3, t4);
  timings_.deposit_s += Seconds(t2, t3) + Seconds(t5, t6);
  timings_.sort_s += Seconds(t4, t4s);
  timings_.collide_s += Seconds(t4s, t5);
  ++timings_.steps;
  time_s_ += dt;
  last_dt_ = dt;
  ++step_;
}

}  // namespace riser::solver

// ------------------------------------------------------------------ restartable state
//
// The state lives under "sim/" as named entries. Layout 2 (the one written) stores every scalar
// under its own name and flags as integers; layout 1 packed the clock, the push's counters, the
// DSMC totals and the pressure system's flags into arrays by position. Both are read, so a
// checkpoint of either layout resumes with the same bits.

namespace riser::solver {
namespace {

constexpr std::int64_t kStateLayout = 2;

template <class S, class T>
struct NamedField {
  const char* name;
  T S::*member;
};

constexpr NamedField<ParcelCounters, std::uint64_t> kCounterCounts[] = {
    {"parcels_in", &ParcelCounters::parcels_in},
    {"parcels_out_top", &ParcelCounters::parcels_out_top},
    {"parcels_out_bottom", &ParcelCounters::parcels_out_bottom},
    {"wall_impacts", &ParcelCounters::wall_impacts},
    {"eps_bound_hits", &ParcelCounters::eps_bound_hits},
    {"eps_bound_hits_last", &ParcelCounters::eps_bound_hits_last},
};
constexpr NamedField<ParcelCounters, double> kCounterMasses[] = {
    {"mass_in_kg", &ParcelCounters::mass_in_kg},
    {"mass_out_top_kg", &ParcelCounters::mass_out_top_kg},
    {"mass_out_bottom_kg", &ParcelCounters::mass_out_bottom_kg},
};
constexpr NamedField<DsmcTotals, std::uint64_t> kDsmcCounts[] = {
    {"steps", &DsmcTotals::steps},
    {"collision_events", &DsmcTotals::collision_events},
    {"parcel_collisions", &DsmcTotals::parcel_collisions},
    {"sticking", &DsmcTotals::sticking},
    {"sliding", &DsmcTotals::sliding},
    {"active_cell_steps", &DsmcTotals::active_cell_steps},
    {"subcycled_cell_steps", &DsmcTotals::subcycled_cell_steps},
    {"substeps", &DsmcTotals::substeps},
    {"max_substeps", &DsmcTotals::max_substeps},
    {"g0_clamped_cell_steps", &DsmcTotals::g0_clamped_cell_steps},
    {"ntc_bound_exceeded", &DsmcTotals::ntc_bound_exceeded},
    {"unguarded_cell_steps", &DsmcTotals::unguarded_cell_steps},
};
constexpr NamedField<DsmcTotals, double> kDsmcValues[] = {
    {"parcel_collisions_g0_one", &DsmcTotals::parcel_collisions_g0_one},
    {"max_guard_probability", &DsmcTotals::max_guard_probability},
};

constexpr NamedField<Parcels, std::vector<double>> kParcelArrays[] = {
    {"x", &Parcels::x}, {"y", &Parcels::y},         {"u", &Parcels::u},
    {"v", &Parcels::v}, {"omega", &Parcels::omega},
};
constexpr NamedField<Parcels, std::vector<std::uint64_t>> kParcelIds[] = {{"id", &Parcels::id}};
constexpr NamedField<GasFields, std::vector<double>> kFieldArrays[] = {
    {"u", &GasFields::u},           {"v", &GasFields::v},
    {"p", &GasFields::p},           {"eps_g", &GasFields::eps_g},
    {"mu_t", &GasFields::mu_t},     {"drag_x", &GasFields::drag_x},
    {"drag_y", &GasFields::drag_y}, {"drag_coeff", &GasFields::drag_coeff},
};

// One entry of each stored type.
void PutValue(StateWriter& w, const std::string& name, std::uint64_t v) { w.PutU64s(name, {v}); }
void PutValue(StateWriter& w, const std::string& name, double v) { w.PutDouble(name, v); }
void PutValue(StateWriter& w, const std::string& name, const std::vector<double>& v) {
  w.PutDoubles(name, v);
}
void PutValue(StateWriter& w, const std::string& name, const std::vector<std::uint64_t>& v) {
  w.PutU64s(name, v);
}
void GetValue(const StateReader& r, const std::string& name, std::uint64_t& v) {
  v = r.GetU64s(name).at(0);
}
void GetValue(const StateReader& r, const std::string& name, double& v) { v = r.GetDouble(name); }
void GetValue(const StateReader& r, const std::string& name, std::vector<double>& v) {
  v = r.GetDoubles(name);
}
void GetValue(const StateReader& r, const std::string& name, std::vector<std::uint64_t>& v) {
  v = r.GetU64s(name);
}

template <class S, class T, std::size_t N>
void PutFields(StateWriter& w, const std::string& prefix, const S& s,
               const NamedField<S, T> (&fields)[N]) {
  for (const auto& f : fields) PutValue(w, prefix + f.name, s.*f.member);
}
template <class S, class T, std::size_t N>
void GetFields(const StateReader& r, const std::string& prefix, S& s,
               const NamedField<S, T> (&fields)[N]) {
  for (const auto& f : fields) GetValue(r, prefix + f.name, s.*f.member);
}

// Layout 1: the positional arrays. Its "dsmc/counts" lacks unguarded_cell_steps (left at 0).
void LoadPackedScalars(const StateReader& r, const std::string& s, double& time_s, double& last_dt,
                       PressureSystemState& pressure, ParcelPushState& ps, DsmcTotals& d) {
  const auto clock = r.GetDoubles(s + "clock");
  time_s = clock.at(0);
  last_dt = clock.at(1);
  const auto flags = r.GetDoubles(s + "gas/pressure/flags");
  pressure.refactor_next = flags.at(0) != 0;
  pressure.just_factorized = flags.at(1) != 0;
  pressure.stale_iterations = flags.size() > 2 ? static_cast<int>(flags[2]) : 0;
  const auto ids = r.GetU64s(s + "push/ids");
  ps.next_id = ids.at(0);
  for (std::size_t k = 0; k < std::size(kCounterCounts); ++k) {
    ps.counters.*kCounterCounts[k].member = ids.at(k + 1);
  }
  const auto mass = r.GetDoubles(s + "push/mass");
  ps.inflow_carry = mass.at(0);
  for (std::size_t k = 0; k < std::size(kCounterMasses); ++k) {
    ps.counters.*kCounterMasses[k].member = mass.at(k + 1);
  }
  const auto dc = r.GetU64s(s + "dsmc/counts");
  for (std::size_t k = 0; k + 1 < std::size(kDsmcCounts); ++k) {
    d.*kDsmcCounts[k].member = dc.at(k);
  }
  const auto dv = r.GetDoubles(s + "dsmc/values");
  for (std::size_t k = 0; k < std::size(kDsmcValues); ++k) d.*kDsmcValues[k].member = dv.at(k);
}

void LoadNamedScalars(const StateReader& r, const std::string& s, double& time_s, double& last_dt,
                      PressureSystemState& pressure, ParcelPushState& ps, DsmcTotals& d) {
  time_s = r.GetDouble(s + "time_s");
  last_dt = r.GetDouble(s + "last_dt_s");
  pressure.refactor_next = r.GetInt(s + "gas/pressure/refactor_next") != 0;
  pressure.just_factorized = r.GetInt(s + "gas/pressure/just_factorized") != 0;
  pressure.stale_iterations = static_cast<int>(r.GetInt(s + "gas/pressure/stale_iterations"));
  ps.next_id = r.GetU64s(s + "push/next_id").at(0);
  ps.inflow_carry = r.GetDouble(s + "push/inflow_carry");
  GetFields(r, s + "push/counters/", ps.counters, kCounterCounts);
  GetFields(r, s + "push/counters/", ps.counters, kCounterMasses);
  GetFields(r, s + "dsmc/", d, kDsmcCounts);
  GetFields(r, s + "dsmc/", d, kDsmcValues);
}

}  // namespace

void RiserSimulation::Save(StateWriter& w) const {
  const std::string s = "sim/";
  w.PutInt(s + "layout", kStateLayout);
  w.PutDouble(s + "time_s", time_s_);
  w.PutDouble(s + "last_dt_s", last_dt_);
  w.PutU64s(s + "step", {step_});
  PutFields(w, s + "parcels/", parcels_, kParcelArrays);
  PutFields(w, s + "parcels/", parcels_, kParcelIds);
  PutFields(w, s + "fields/", fields_, kFieldArrays);
  const GasSolverState g = gas_.State();
  w.PutDoubles(s + "gas/eps_now", g.eps_now);
  w.PutDoubles(s + "gas/eps_before", g.eps_before);
  w.PutDouble(s + "gas/dt_last", g.dt_last);
  w.PutDoubles(s + "gas/phi", g.phi);
  w.PutDoubles(s + "gas/pressure/coeff_assembled", g.pressure.coeff_assembled);
  w.PutDoubles(s + "gas/pressure/coeff_factorized", g.pressure.coeff_factorized);
  w.PutInt(s + "gas/pressure/refactor_next", g.pressure.refactor_next ? 1 : 0);
  w.PutInt(s + "gas/pressure/just_factorized", g.pressure.just_factorized ? 1 : 0);
  w.PutInt(s + "gas/pressure/stale_iterations", g.pressure.stale_iterations);
  const ParcelPushState& ps = push_.state();
  w.PutU64s(s + "push/next_id", {ps.next_id});
  w.PutDouble(s + "push/inflow_carry", ps.inflow_carry);
  PutFields(w, s + "push/counters/", ps.counters, kCounterCounts);
  PutFields(w, s + "push/counters/", ps.counters, kCounterMasses);
  w.PutDoubles(s + "push/wall_impulse_y", ps.wall_impulse_y);
  PutFields(w, s + "dsmc/", dsmc_.totals(), kDsmcCounts);
  PutFields(w, s + "dsmc/", dsmc_.totals(), kDsmcValues);
}

void RiserSimulation::Load(const StateReader& r) {
  const std::string s = "sim/";
  const std::int64_t layout = r.Has(s + "layout") ? r.GetInt(s + "layout") : 1;
  if (layout < 1 || layout > kStateLayout) {
    throw std::runtime_error("checkpoint: sim/layout = " + std::to_string(layout) +
                             ": this build reads layouts 1 to " + std::to_string(kStateLayout) +
                             " (a checkpoint of a newer riser?)");
  }
  step_ = r.GetU64s(s + "step").at(0);
  GetFields(r, s + "parcels/", parcels_, kParcelArrays);
  GetFields(r, s + "parcels/", parcels_, kParcelIds);
  GetFields(r, s + "fields/", fields_, kFieldArrays);
  GasSolverState g;
  g.eps_now = r.GetDoubles(s + "gas/eps_now");
  g.eps_before = r.GetDoubles(s + "gas/eps_before");
  g.dt_last = r.GetDouble(s + "gas/dt_last");
  g.phi = r.GetDoubles(s + "gas/phi");
  g.pressure.coeff_assembled = r.GetDoubles(s + "gas/pressure/coeff_assembled");
  g.pressure.coeff_factorized = r.GetDoubles(s + "gas/pressure/coeff_factorized");
  ParcelPushState ps;
  ps.wall_impulse_y = r.GetDoubles(s + "push/wall_impulse_y");
  DsmcTotals d;
  if (layout == 1) {
    LoadPackedScalars(r, s, time_s_, last_dt_, g.pressure, ps, d);
  } else {
    LoadNamedScalars(r, s, time_s_, last_dt_, g.pressure, ps, d);
  }
  gas_.Restore(g);
  push_.set_state(ps);
  dsmc_.set_totals(d);
}

}  // namespace riser::solver
