// Box cases and kinetic-theory expectations shared by the DSMC tests.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>

#include "solver/case_params.h"
#include "solver/collision_dsmc.h"
#include "solver/porosity.h"
#include "solver/radial_distribution.h"

namespace riser::solver::testing {

constexpr double kD = 1e-4;      // particle diameter [m]
constexpr double kDepth = 1e-3;  // slab depth [m]
constexpr double kTheta0 = 1.0;  // initial granular temperature [m^2/s^2]

// Mean free path l = 1 / (n pi d^2 g0) = d / (6 eps_s g0) [m]: speed sqrt(pi theta) over nu.
inline double MeanFreePath(double eps_s, double g0) { return kD / (6.0 * eps_s * g0); }

// Periodic box of nx x ny square cells of side cell_m, holding parcels_per_cell parcels per cell
// on average at solids fraction eps_s (real_per_parcel chosen to match), slab depth kDepth.
inline CaseParams BoxCase(double eps_s, int nx, int ny, double cell_m, int parcels_per_cell,
                          int subcells, CollisionScheme scheme, bool g0, double e) {
  CaseParams p;
  p.name = "box_cooling";
  p.scene = Scene::kPeriodicBox;
  p.seed = 12345;
  p.nx = nx;
  p.ny = ny;
  p.width_m = nx * cell_m;
  p.height_m = ny * cell_m;
  p.depth_model = DepthModel::kSlab;
  p.depth_m = kDepth;
  p.subcells_x = subcells;
  p.subcells_y = subcells;
  p.d_p = kD;
  p.rho_s = 1700;
  p.e_pp = e;
  p.mu_f = 0;
  p.beta0 = -1;
  p.eps_s_max = 0.63;
  const double parcels = static_cast<double>(parcels_per_cell) * nx * ny;
  p.real_per_parcel =
      eps_s * p.width_m * p.height_m * kDepth / (parcels * (std::numbers::pi / 6.0) * kD * kD * kD);
  p.box_eps_s = eps_s;
  p.box_theta = kTheta0;
  p.models.collisions = scheme;
  p.models.radial_distribution = g0;
  p.models.rotation = true;
  p.gravity = 0;
  return p;
}

// Mean over parcels of n_c (N_c - 1) / N_c g0(eps_c) [1/m^3] when M parcels are placed
// independently and uniformly over C cells (N_c binomial(M, 1/C)): per-parcel rate / (pi d^2
// <|g|>).
//   = (1/M) E[sum_c (N_c - 1) n(N_c) g0(N_c)] = (C/M) sum_k pmf(k) (k - 1) n(k) g0(k).
// Without g0 this is exactly n (M - 1) / M (E[k(k-1)] = M(M-1)/C^2). g0 uses the driver's clamp
// (g0 <= 100). This is the expectation the DSMC must reproduce; g0(mean eps_s) differs from it
// by the fluctuation of the cell counts, O(1 / N_c).
inline double ExpectedPartnerDensityG0(const CaseParams& p, std::size_t m) {
  const double c = static_cast<double>(p.nx) * p.ny;
  const double md = static_cast<double>(m);
  const double lp = std::log(1.0 / c), lq = std::log1p(-1.0 / c);
  const double area = (p.width_m / p.nx) * (p.height_m / p.ny);
  const double clamp = p.eps_s_max * std::pow(1.0 - 1.0 / 100.0, 3);
  double sum = 0;
  for (std::size_t k = 2; k <= m; ++k) {
    const double kd = static_cast<double>(k);
    const double lpmf = std::lgamma(md + 1) - std::lgamma(kd + 1) - std::lgamma(md - kd + 1) +
                        kd * lp + (md - kd) * lq;
    if (lpmf < -700) {
      if (kd > md / c) break;
      continue;
    }
    const double eps =
        SolidsFractionOfCell(kd * p.real_per_parcel, area, p.d_p, p.depth_model, p.depth_m);
    const double g0 = p.models.radial_distribution
                          ? RadialDistributionG0(std::min(eps, clamp), p.eps_s_max)
                          : 1.0;
    sum += std::exp(lpmf) * (kd - 1.0) * NumberDensity(eps, p.d_p) * g0;
  }
  return sum * c / md;
}

// Per-parcel collision frequency nu = n_eff pi d^2 <|g|>, <|g|> = sqrt(pi theta) for a 2D
// Maxwellian (|g| is Rayleigh with sigma^2 = 2 theta, mean sigma sqrt(pi/2)).
inline double CollisionFrequency(double n_eff_g0, double theta) {
  return n_eff_g0 * std::numbers::pi * kD * kD * std::sqrt(std::numbers::pi * theta);
}

// Haff's law for smooth inelastic spheres moving in the plane. Per collision the pair loses
// (m/4)(1 - e^2) g_n^2; collisions sample |g| with weight |g| (<|g|^3>/<|g|> = 6 theta) and the
// in-plane impact angle with <cos^2 a> = 2/3, so <g_n^2> = 4 theta and the loss is m (1 - e^2)
// theta per collision. With E = M m theta and M nu / 2 collisions per unit time:
//   d theta / dt = -(1/2)(1 - e^2) nu(theta) theta,  nu = nu0 sqrt(theta / theta0)
//   => theta(t) = theta0 / (1 + t / tau)^2,  tau = 4 / ((1 - e^2) nu0).
// (Nanbu: each parcel collides at rate nu as the one that changes and loses on average
// m (1 - e^2) theta / 2: the same tau.) Cumulative parcel collisions per parcel:
//   int_0^t nu dt = nu0 tau ln(1 + t / tau).
// Modified Nanbu with one collision step (no sub-cycling): parcel i of a group of N_p draws one
// candidate k != i with probability 1/N_p each and collides with probability min(1, N_p P_ik),
// N_p P_ik = a |g_ik| / <|g|>, a = N_p nu_c dt / (N_p - 1) (nu_c the per-parcel rate of its cell).
// For an in-plane Maxwellian |g| is Rayleigh with sigma^2 = 2 theta and mean gbar = sqrt(pi theta);
// with c = gbar / a, integrating by parts,
//   E[min(1, |g| / c)] = (1/c) int_0^c g f(g) dg + P(|g| > c) = gbar erf(c / (sigma sqrt 2)) / c
//                      = a erf(sqrt(pi) / (2 a)),
// so a parcel collides with probability ((N_p - 1)/N_p) a erf(...) = nu_c dt erf(sqrt(pi)/(2 a))
// per step: the kinetic count nu_c dt times erf(sqrt(pi) / (2 a)), which is 1 to 1e-6 for a < 0.2
// and falls as 1/a beyond a = 1 (at most one collision per parcel and step).
inline double NanbuSingleStepFraction(double nu_dt, double np) {
  const double a = nu_dt * np / (np - 1.0);
  return a > 0 ? std::erf(std::sqrt(std::numbers::pi) / (2.0 * a)) : 1.0;
}

// Expected parcel collisions of the DSMC step just taken by `dsmc` (its sort and cell counters),
// for velocities of granular temperature theta at the start of the step and one sub-cell per cell
// (group = cell, N_p = N_c): sum_c N_c nu_c dt with nu_c = n_c (N_c - 1)/N_c pi d^2 g0_c
// sqrt(pi theta); with `single_step` (sub-cycling off) each cell's count is multiplied by
// NanbuSingleStepFraction(nu_c dt, N_c). With restitution e < 1 the sub-cycled step cools along
// Haff's law from theta (the cell at its own rate), so its count is nu_c tau ln(1 + dt / tau) =
// nu_c dt ln(1 + x) / x, x = (1 - e^2) nu_c dt / 4; a single step cannot cool within itself.
inline double ExpectedStepCollisions(const DsmcCollisions& dsmc, const CaseParams& p, double theta,
                                     double dt, bool single_step, double e = 1.0) {
  double sum = 0;
  const DsmcCellCounters& cc = dsmc.cell_counters();
  for (std::size_t c = 0; c < cc.eps_s.size(); ++c) {
    const double nc = static_cast<double>(dsmc.sort().cell_end(c) - dsmc.sort().cell_begin(c));
    if (nc < 2) continue;
    const double nu = NumberDensity(cc.eps_s[c], p.d_p) * (nc - 1.0) / nc * std::numbers::pi *
                      p.d_p * p.d_p * cc.g0[c] * std::sqrt(std::numbers::pi * theta);
    const double x = 0.25 * (1.0 - e * e) * nu * dt;
    const double cooling = x > 1e-12 ? std::log1p(x) / x : 1.0;
    sum += nc * nu * dt * (single_step ? NanbuSingleStepFraction(nu * dt, nc) : cooling);
  }
  return sum;
}

inline double HaffTau(double e, double nu0) { return 4.0 / ((1.0 - e * e) * nu0); }
inline double HaffTheta(double t, double tau) { return kTheta0 / ((1 + t / tau) * (1 + t / tau)); }

}  // namespace riser::solver::testing
