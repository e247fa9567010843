#include "solver/scene_box.h"

#include <chrono>
#include <cmath>
#include <numbers>

#include "solver/porosity.h"
#include "solver/rng.h"
#include "solver/stopwatch.h"

namespace riser::solver {

Grid BoxGrid(const CaseParams& params) {
  Grid g;
  g.nx = params.nx;
  g.ny = params.ny;
  g.width_m = params.width_m;
  g.height_m = params.height_m;
  g.periodic_x = true;
  g.periodic_y = true;
  return g;
}

std::size_t BoxParcelCount(const CaseParams& params) {
  const double d = params.d_p;
  const double area = params.width_m * params.height_m;
  double real = 0;
  if (params.depth_model == DepthModel::kSlab) {
    real = params.box_eps_s * area * params.depth_m / ((std::numbers::pi / 6.0) * d * d * d);
  } else {
    const double a = std::pow(params.box_eps_s / kMonolayerTo3D, 2.0 / 3.0);  // Eq. (29)
    real = a * area / (0.25 * std::numbers::pi * d * d);
  }
  return static_cast<std::size_t>(std::llround(real / params.real_per_parcel));
}

double BoxSolidsFraction(const CaseParams& params, std::size_t parcels) {
  return SolidsFractionOfCell(static_cast<double>(parcels) * params.real_per_parcel,
                              params.width_m * params.height_m, params.d_p, params.depth_model,
                              params.depth_m);
}

Parcels InitBoxParcels(const CaseParams& params) {
  const std::size_t m = BoxParcelCount(params);
  const CounterRng rng(params.seed, RngPurpose::kInitialState);
  Parcels p;
  p.reserve(m);
  for (std::size_t k = 0; k < m; ++k) {
    double pos[4];
    double vel[2];
    rng.Uniform4(0, k, 0, pos);
    rng.Normal2(0, k, 1, vel);
    p.push_back(pos[0] * params.width_m, pos[1] * params.height_m, vel[0], vel[1], 0.0, k);
  }
  if (m == 0) return p;
  double su = 0, sv = 0;
  for (std::size_t k = 0; k < m; ++k) {
    su += p.u[k];
    sv += p.v[k];
  }
  su /= static_cast<double>(m);
  sv /= static_cast<double>(m);
  for (std::size_t k = 0; k < m; ++k) {
    p.u[k] -= su;
    p.v[k] -= sv;
  }
  const double theta = GranularTemperature(p);
  const double scale = theta > 0 ? std::sqrt(params.box_theta / theta) : 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    p.u[k] *= scale;
    p.v[k] *= scale;
  }
  return p;
}

double GranularTemperature(const Parcels& p) {
  const std::size_t m = p.size();
  if (m == 0) return 0;
  double su = 0, sv = 0;
  for (std::size_t k = 0; k < m; ++k) {
    su += p.u[k];
    sv += p.v[k];
  }
  const double mu = su / static_cast<double>(m);
  const double mv = sv / static_cast<double>(m);
  double s = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const double a = p.u[k] - mu;
    const double b = p.v[k] - mv;
    s += a * a + b * b;
  }
  return s / (2.0 * static_cast<double>(m));
}

double RotationalTemperature(const Parcels& p, double d_p, double inertia_factor) {
  const std::size_t m = p.size();
  if (m == 0) return 0;
  double s = 0;
  for (std::size_t k = 0; k < m; ++k) s += p.omega[k] * p.omega[k];
  return inertia_factor * d_p * d_p * s / static_cast<double>(m);
}

void FreeFlightPeriodic(Parcels& p, const Grid& grid, double dt_s) {
  const std::size_t m = p.size();
  const double w = grid.width_m;
  const double h = grid.height_m;
  double* x = p.x.data();
  double* y = p.y.data();
  const double* u = p.u.data();
  const double* v = p.v.data();
#pragma omp parallel for simd schedule(static)
  for (std::size_t k = 0; k < m; ++k) {
    double xn = x[k] + u[k] * dt_s;
    double yn = y[k] + v[k] * dt_s;
    // One period at most per step in practice; the floor form covers anything larger.
    if (xn < 0.0) xn += w;
    if (xn >= w) xn -= w;
    if (yn < 0.0) yn += h;
    if (yn >= h) yn -= h;
    if (!(xn >= 0.0 && xn < w)) xn -= w * std::floor(xn / w);
    if (!(yn >= 0.0 && yn < h)) yn -= h * std::floor(yn / h);
    x[k] = xn;
    y[k] = yn;
  }
}

BoxCooling::BoxCooling(const CaseParams& params, DsmcSettings settings)
    : params_(params),
      settings_(settings),
      grid_(BoxGrid(params)),
      parcels_(InitBoxParcels(params)),
      dsmc_(params, grid_, settings) {}

void BoxCooling::Step(double dt_s) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  FreeFlightPeriodic(parcels_, grid_, dt_s);
  const auto t1 = Clock::now();
  dsmc_.Sort(parcels_);
  const auto t2 = Clock::now();
  dsmc_.CollideSorted(parcels_, dt_s, step_);
  const auto t3 = Clock::now();
  timings_.move_s += Seconds(t0, t1);
  timings_.sort_s += Seconds(t1, t2);
  timings_.collide_s += Seconds(t2, t3);
  ++step_;
  time_s_ += dt_s;
}

BoxCoolingSample BoxCooling::Sample() const {
  BoxCoolingSample s;
  s.time_s = time_s_;
  s.theta = GranularTemperature(parcels_);
  s.theta_rot = RotationalTemperature(parcels_, params_.d_p, settings_.inertia_factor);
  const DsmcTotals& t = dsmc_.totals();
  s.parcel_collisions = t.parcel_collisions;
  s.collision_events = t.collision_events;
  s.subcycled_cell_steps = t.subcycled_cell_steps;
  s.max_guard_probability = t.max_guard_probability;
  return s;
}

std::vector<BoxCoolingSample> RunBoxCooling(const CaseParams& params, double dt_s, int steps,
                                            int sample_every, DsmcSettings settings) {
  BoxCooling box(params, settings);
  std::vector<BoxCoolingSample> out;
  out.push_back(box.Sample());
  for (int s = 1; s <= steps; ++s) {
    box.Step(dt_s);
    if (s % sample_every == 0 || s == steps) out.push_back(box.Sample());
  }
  return out;
}

}  // namespace riser::solver
