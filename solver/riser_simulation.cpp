#include "solver/riser_simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace riser::solver {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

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
  // pressure of the gas column is the gas solver's to build in its first steps.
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

namespace riser::solver {

void RiserSimulation::Save(StateWriter& w) const {
  const std::string s = "sim/";
  w.PutDoubles(s + "clock", {time_s_, last_dt_});
  w.PutU64s(s + "step", {step_});
  w.PutDoubles(s + "parcels/x", parcels_.x);
  w.PutDoubles(s + "parcels/y", parcels_.y);
  w.PutDoubles(s + "parcels/u", parcels_.u);
  w.PutDoubles(s + "parcels/v", parcels_.v);
  w.PutDoubles(s + "parcels/omega", parcels_.omega);
  w.PutU64s(s + "parcels/id", parcels_.id);
  w.PutDoubles(s + "fields/u", fields_.u);
  w.PutDoubles(s + "fields/v", fields_.v);
  w.PutDoubles(s + "fields/p", fields_.p);
  w.PutDoubles(s + "fields/eps_g", fields_.eps_g);
  w.PutDoubles(s + "fields/mu_t", fields_.mu_t);
  w.PutDoubles(s + "fields/drag_x", fields_.drag_x);
  w.PutDoubles(s + "fields/drag_y", fields_.drag_y);
  w.PutDoubles(s + "fields/drag_coeff", fields_.drag_coeff);
  const GasSolverState g = gas_.State();
  w.PutDoubles(s + "gas/eps_now", g.eps_now);
  w.PutDoubles(s + "gas/eps_before", g.eps_before);
  w.PutDouble(s + "gas/dt_last", g.dt_last);
  w.PutDoubles(s + "gas/phi", g.phi);
  w.PutDoubles(s + "gas/pressure/coeff_assembled", g.pressure.coeff_assembled);
  w.PutDoubles(s + "gas/pressure/coeff_factorized", g.pressure.coeff_factorized);
  w.PutDoubles(s + "gas/pressure/flags",
               {g.pressure.refactor_next ? 1.0 : 0.0, g.pressure.just_factorized ? 1.0 : 0.0,
                static_cast<double>(g.pressure.stale_iterations)});
  const ParcelPushState& ps = push_.state();
  const ParcelCounters& pc = ps.counters;
  w.PutU64s(s + "push/ids", {ps.next_id, pc.parcels_in, pc.parcels_out_top, pc.parcels_out_bottom,
                             pc.wall_impacts, pc.eps_bound_hits, pc.eps_bound_hits_last});
  w.PutDoubles(s + "push/wall_impulse_y", ps.wall_impulse_y);
  w.PutDoubles(s + "push/mass",
               {ps.inflow_carry, pc.mass_in_kg, pc.mass_out_top_kg, pc.mass_out_bottom_kg});
  const DsmcTotals& d = dsmc_.totals();
  w.PutU64s(s + "dsmc/counts", {d.steps, d.collision_events, d.parcel_collisions, d.sticking,
                                d.sliding, d.active_cell_steps, d.subcycled_cell_steps, d.substeps,
                                d.max_substeps, d.g0_clamped_cell_steps, d.ntc_bound_exceeded});
  w.PutDoubles(s + "dsmc/values", {d.parcel_collisions_g0_one, d.max_guard_probability});
}

void RiserSimulation::Load(const StateReader& r) {
  const std::string s = "sim/";
  const auto clock = r.GetDoubles(s + "clock");
  time_s_ = clock.at(0);
  last_dt_ = clock.at(1);
  step_ = r.GetU64s(s + "step").at(0);
  parcels_.x = r.GetDoubles(s + "parcels/x");
  parcels_.y = r.GetDoubles(s + "parcels/y");
  parcels_.u = r.GetDoubles(s + "parcels/u");
  parcels_.v = r.GetDoubles(s + "parcels/v");
  parcels_.omega = r.GetDoubles(s + "parcels/omega");
  parcels_.id = r.GetU64s(s + "parcels/id");
  fields_.u = r.GetDoubles(s + "fields/u");
  fields_.v = r.GetDoubles(s + "fields/v");
  fields_.p = r.GetDoubles(s + "fields/p");
  fields_.eps_g = r.GetDoubles(s + "fields/eps_g");
  fields_.mu_t = r.GetDoubles(s + "fields/mu_t");
  fields_.drag_x = r.GetDoubles(s + "fields/drag_x");
  fields_.drag_y = r.GetDoubles(s + "fields/drag_y");
  fields_.drag_coeff = r.GetDoubles(s + "fields/drag_coeff");
  GasSolverState g;
  g.eps_now = r.GetDoubles(s + "gas/eps_now");
  g.eps_before = r.GetDoubles(s + "gas/eps_before");
  g.dt_last = r.GetDouble(s + "gas/dt_last");
  g.phi = r.GetDoubles(s + "gas/phi");
  g.pressure.coeff_assembled = r.GetDoubles(s + "gas/pressure/coeff_assembled");
  g.pressure.coeff_factorized = r.GetDoubles(s + "gas/pressure/coeff_factorized");
  const auto flags = r.GetDoubles(s + "gas/pressure/flags");
  g.pressure.refactor_next = flags.at(0) != 0;
  g.pressure.just_factorized = flags.at(1) != 0;
  // Checkpoints written before the amortised refactorisation rule hold two flags.
  g.pressure.stale_iterations = flags.size() > 2 ? static_cast<int>(flags[2]) : 0;
  gas_.Restore(g);
  const auto ids = r.GetU64s(s + "push/ids");
  const auto mass = r.GetDoubles(s + "push/mass");
  ParcelPushState ps;
  ps.next_id = ids.at(0);
  ps.counters.parcels_in = ids.at(1);
  ps.counters.parcels_out_top = ids.at(2);
  ps.counters.parcels_out_bottom = ids.at(3);
  ps.counters.wall_impacts = ids.at(4);
  ps.counters.eps_bound_hits = ids.at(5);
  ps.counters.eps_bound_hits_last = ids.at(6);
  ps.inflow_carry = mass.at(0);
  ps.counters.mass_in_kg = mass.at(1);
  ps.counters.mass_out_top_kg = mass.at(2);
  ps.counters.mass_out_bottom_kg = mass.at(3);
  ps.wall_impulse_y = r.GetDoubles(s + "push/wall_impulse_y");
  push_.set_state(ps);
  const auto dc = r.GetU64s(s + "dsmc/counts");
  const auto dv = r.GetDoubles(s + "dsmc/values");
  DsmcTotals d;
  d.steps = dc.at(0);
  d.collision_events = dc.at(1);
  d.parcel_collisions = dc.at(2);
  d.sticking = dc.at(3);
  d.sliding = dc.at(4);
  d.active_cell_steps = dc.at(5);
  d.subcycled_cell_steps = dc.at(6);
  d.substeps = dc.at(7);
  d.max_substeps = dc.at(8);
  d.g0_clamped_cell_steps = dc.at(9);
  d.ntc_bound_exceeded = dc.at(10);
  d.parcel_collisions_g0_one = dv.at(0);
  d.max_guard_probability = dv.at(1);
  dsmc_.set_totals(d);
}

}  // namespace riser::solver
