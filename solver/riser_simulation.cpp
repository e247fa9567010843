#include "solver/riser_simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace riser::solver {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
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
  const auto expected = static_cast<std::size_t>(
      std::min(5e7, params_.inflow_parcels_per_s * params_.height_m /
                        std::max(0.1, params_.superficial_velocity)));
  parcels_.reserve(expected);
}

double RiserSimulation::NextDt() const {
  double dt = params_.models.gas_solve ? gas_.CaseDt() : params_.fixed_dt_s;
  if (params_.adaptive_dt) {
    double vmax = params_.inlet_velocity;
    for (std::size_t k = 0; k < parcels_.size(); ++k) {
      vmax = std::max(vmax, std::abs(parcels_.u[k]) / grid_.dx() * grid_.dy());
      vmax = std::max(vmax, std::abs(parcels_.v[k]));
    }
    // vmax is expressed as a vertical speed: |u| is scaled by dy/dx so one bound covers both.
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
  if (collisions_on()) dsmc_.Step(parcels_, dt, step_);
  const auto t5 = clock::now();
  // 5. Solids fraction at the new positions, for the next gas step.
  push_.DepositSolids(parcels_, fields_);
  const auto t6 = clock::now();

  timings_.gas_s += Seconds(t0, t1);
  timings_.push_s += Seconds(t1, t2) + Seconds(t3, t4);
  timings_.deposit_s += Seconds(t2, t3) + Seconds(t5, t6);
  timings_.collide_s += Seconds(t4, t5);
  ++timings_.steps;
  time_s_ += dt;
  last_dt_ = dt;
  ++step_;
}

}  // namespace riser::solver
