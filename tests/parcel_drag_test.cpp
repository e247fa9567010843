// Drag and time integration of Eq. (12)-(16): the single-sphere limit, the Table 1 terminal
// velocity through the single_parcel scene, and the stability of the two integrators.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "solver/case_params.h"
#include "solver/drag_difelice.h"
#include "solver/parcel_motion.h"
#include "solver/scene_single_parcel.h"

namespace riser::solver {
namespace {

// Table 1 particle and gas.
constexpr double kD = 1e-4, kRhoS = 1700, kRhoG = 1.2, kMu = 1.5e-5, kG = 9.81;

double Mass() { return kRhoS * std::numbers::pi / 6.0 * kD * kD * kD; }

CaseParams SettlingCase() {
  CaseParams c;
  c.scene = Scene::kSingleParcel;
  c.width_m = 0.08;
  c.height_m = 10.0;
  c.nx = 4;
  c.ny = 10;
  c.d_p = kD;
  c.rho_s = kRhoS;
  c.rho_g = kRhoG;
  c.mu_g = kMu;
  c.gravity = kG;
  c.release_x_m = 0.04;
  c.release_y_m = 9.0;
  c.end_time_s = 1.0;
  c.models.wall_restitution = WallRestitution::kImpactAngle;
  return c;
}

TEST(ParcelDrag, DiFeliceReducesToSingleSphereDragAtUnitVoidFraction) {
  // At eps_g = 1 the drag must be C_d0 (pi d^2 / 8) rho_g w^2 with C_d0 of Eq. (14) (the corrected
  // 1/8 prefactor of Eq. 13); K w is that force.
  for (double w : {1e-3, 0.1, 0.4181, 3.0, 30.0}) {
    const double re = kRhoG * kD * w / kMu;
    const double expected = DallavalleCd(re) * std::numbers::pi * kD * kD / 8.0 * kRhoG * w * w;
    EXPECT_NEAR(DiFeliceDragCoefficient(kD, kRhoG, kMu, 1.0, w) * w / expected, 1.0, 1e-13) << w;
  }
  // Zero slip: the creeping-flow limit (pi/8) 23.04 d mu = 2.88 pi d mu, finite (no 0/0).
  EXPECT_NEAR(DiFeliceDragCoefficient(kD, kRhoG, kMu, 1.0, 0.0), 2.88 * std::numbers::pi * kD * kMu,
              1e-15);
  // eps_g = 0.8 at Re_s = 10^1.5: delta = 3.05, so K = (pi/8) d^2 rho_g C_d0 |w| 0.8^(2 - 3.05).
  const double w = std::pow(10.0, 1.5) * kMu / (0.8 * kRhoG * kD);
  const double k08 = std::numbers::pi / 8.0 * kD * kD * kRhoG * DallavalleCd(std::pow(10.0, 1.5)) *
                     w * std::pow(0.8, 2.0 - 3.05);
  EXPECT_NEAR(DiFeliceDragCoefficient(kD, kRhoG, kMu, 0.8, w) / k08, 1.0, 1e-12);
}

TEST(ParcelDrag, Table1ParticleFromRestReachesTerminalVelocity) {
  // Eq. (14)-(16) at eps_g = 1 with the buoyancy of the hydrostatic still air: the closed form
  // gives w_t = 0.41812 m/s (Re_t = 3.345); Stokes' law would give 0.618 m/s. tau_p = 0.0630 s, so
  // after 1 s (16 tau_p) the transient e^(-t/tau) is far below 0.5%; the integrator's fixed point
  // is exact, so the agreement is much closer than the required 0.5%.
  const CaseParams c = SettlingCase();
  const auto track = RunSingleParcel(c);
  ASSERT_GT(track.size(), 100u);
  const double wt = TerminalVelocity(kRhoS, kRhoG, kD, kMu, kG);
  const double v_end = -track.back().v;
  std::printf(
      "terminal velocity: simulated %.9f m/s, Eq. (14)-(16) closed form %.9f m/s (dt %.4g s)\n",
      v_end, wt, SingleParcelTimeStep(c));
  EXPECT_NEAR(wt, 0.41812, 1e-5);
  EXPECT_NEAR(v_end / wt, 1.0, 0.005);
  EXPECT_NEAR(v_end / wt, 1.0, 1e-9);
  EXPECT_NEAR(track.back().t_s, 1.0, 1e-12);
  EXPECT_EQ(track.back().u, 0.0);
}

// Relaxation of a parcel towards gas moving at ug (gravity off) with explicit Euler at
// dt = h tau_p, the drag recomputed from the current slip each step as in the driver. Returns the
// slip after `steps` steps divided by the initial slip.
double EulerSlipGrowth(double h, double ug, int steps) {
  const double tau_p = StokesRelaxationTime(kRhoS, kD, kMu);
  const double m = Mass();
  double v = 0, y = 0;
  for (int s = 0; s < steps; ++s) {
    const double k = DiFeliceDragCoefficient(kD, kRhoG, kMu, 1.0, std::abs(ug - v));
    const TranslationStep t =
        Translate(0, y, 0, v, 0, ug, 0, 0, k / m, m, h * tau_p, DragIntegration::kExplicitEuler);
    v = t.v;
    y = t.y;
    if (!std::isfinite(v) || std::abs(v - ug) > 1e6 * std::abs(ug)) return INFINITY;
  }
  return std::abs(v - ug) / std::abs(ug);
}

// Settling from slightly below the terminal velocity with gravity and the hydrostatic buoyancy;
// returns the velocity error after `steps` steps over the initial error.
double EulerSettlingGrowth(double h, DragIntegration scheme, int steps) {
  const double tau_p = StokesRelaxationTime(kRhoS, kD, kMu);
  const double m = Mass();
  const double wt = TerminalVelocity(kRhoS, kRhoG, kD, kMu, kG);
  const double ay = -kG * (1.0 - kRhoG / kRhoS);
  const double e0 = 1e-9;
  double v = -wt * (1.0 - e0), y = 0;
  for (int s = 0; s < steps; ++s) {
    const double k = DiFeliceDragCoefficient(kD, kRhoG, kMu, 1.0, std::abs(v));
    const TranslationStep t = Translate(0, y, 0, v, 0, 0, 0, ay, k / m, m, h * tau_p, scheme);
    v = t.v;
    y = t.y;
    if (!std::isfinite(v) || std::abs(v) > 1e3) return INFINITY;
  }
  return std::abs(v + wt) / (wt * e0);
}

// Bisection for the dt / tau_p where `unstable` switches from false to true, in [lo, hi].
template <class F>
double Boundary(double lo, double hi, F unstable) {
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    (unstable(mid) ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(ParcelStability, ExplicitEulerDivergesBeyondTwiceTheDragTime) {
  // Linearised about the equilibrium slip w*, explicit Euler multiplies the slip error by
  // 1 - dt f'(w*) / m each step and diverges once dt > 2 m / f'(w*), with
  //   f(w) = c w (0.63 sqrt(w) + b)^2,  f'(w) = c (0.63 sqrt(w) + b)(1.26 sqrt(w) + b),
  //   c = (pi/8) d^2 rho_g,  b = 4.8 sqrt(mu / (rho_g d)).
  // (a) Creeping flow (gas at 1e-9 m/s, Re ~ 1e-8): f'(0) = c b^2 = 2.88 pi d mu, so the boundary
  // is
  //     dt = 2 rho_s d^2 / (17.28 mu) = (2 x 18 / 17.28) tau_p = 2.0833 tau_p (Dallavalle's
  //     creeping limit 23.04/Re is 4% below Stokes' 24/Re, hence slightly above 2 tau_p).
  // (b) Table 1 particle settling at w_t = 0.4181 m/s (Re_t = 3.34): f'(w_t) is 1.83 times f'(0)
  //     and the boundary drops to 1.1351 tau_p.
  const double c = std::numbers::pi / 8.0 * kD * kD * kRhoG;
  const double b = 4.8 * std::sqrt(kMu / (kRhoG * kD));
  const double tau_p = StokesRelaxationTime(kRhoS, kD, kMu);
  const double predicted_a = 2.0 * Mass() / (c * b * b) / tau_p;
  const double wt = TerminalVelocity(kRhoS, kRhoG, kD, kMu, kG);
  const double st = std::sqrt(wt);
  const double predicted_b = 2.0 * Mass() / (c * (0.63 * st + b) * (1.26 * st + b)) / tau_p;
  EXPECT_NEAR(predicted_a, 2.0 * 18.0 / 17.28, 1e-12);
  EXPECT_NEAR(predicted_b, 1.1351, 1e-4);

  // Coarse scan of dt / tau_p from 0.25 to 4 in steps of 0.25, then bisection.
  constexpr int kSteps = 200000;
  std::printf("explicit Euler scan (creeping case), slip growth after 2000 steps:\n");
  bool seen_unstable = false;
  for (double h = 0.25; h <= 4.0 + 1e-12; h += 0.25) {
    const double g = EulerSlipGrowth(h, 1e-9, 2000);
    std::printf("  dt/tau_p = %.2f  growth %.3g\n", h, g);
    if (h <= 2.0) {
      EXPECT_LT(g, 1.0) << h;  // stable up to 2 tau_p
    } else {
      EXPECT_GT(g, 1.0) << h;  // diverges beyond (the boundary is 2.083 tau_p)
    }
    seen_unstable = seen_unstable || g > 1.0;
  }
  EXPECT_TRUE(seen_unstable);
  const double found_a =
      Boundary(1.5, 3.0, [](double h) { return EulerSlipGrowth(h, 1e-9, kSteps) > 1.0; });
  const double found_b = Boundary(0.5, 2.0, [](double h) {
    return EulerSettlingGrowth(h, DragIntegration::kExplicitEuler, kSteps) > 1.0;
  });
  std::printf(
      "explicit Euler boundary: creeping flow dt = %.5f tau_p (predicted %.5f); "
      "Table 1 settling dt = %.5f tau_p (predicted %.5f)\n",
      found_a, predicted_a, found_b, predicted_b);
  EXPECT_NEAR(found_a, predicted_a, 1e-3);
  EXPECT_NEAR(found_b, predicted_b, 1e-3);
}

TEST(ParcelStability, ExponentialIntegratorStableAndAccurateAtTenTauP) {
  // The exponential scheme damps the slip error by exp(-dt K/m) < 1 for any dt: from slightly off
  // the terminal velocity the error must shrink at every dt/tau_p up to 100.
  for (double h : {0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 100.0}) {
    EXPECT_LT(EulerSettlingGrowth(h, DragIntegration::kExponential, 200), 1e-6) << h;
  }
  // Accuracy at dt = 10 tau_p, from rest (the worst case: Re grows from 0 to 3.3 within the first
  // step), through the driver with its default two corrector passes (K re-evaluated at the
  // step-averaged slip). Reference: dt = tau_p / 1000 (relative error ~1e-8). After 2 s both sit at
  // the exact fixed point w_t (velocity to 1e-6), and the fall distance (0.820 m) agrees to 1%
  // (measured 0.53%; frozen K without correction would be 13% off, one pass 2.2%).
  const CaseParams base = SettlingCase();
  CaseParams fine = base, coarse = base;
  const double tau_p = StokesRelaxationTime(kRhoS, kD, kMu);
  fine.adaptive_dt = coarse.adaptive_dt = false;
  fine.fixed_dt_s = tau_p / 1000.0;
  coarse.fixed_dt_s = 10.0 * tau_p;
  fine.end_time_s = coarse.end_time_s = 2.0;
  fine.release_y_m = coarse.release_y_m = 9.5;
  const auto tf = RunSingleParcel(fine);
  const auto tc = RunSingleParcel(coarse);
  const double drop_f = 9.5 - tf.back().y_m;
  const double drop_c = 9.5 - tc.back().y_m;
  std::printf(
      "dt = 10 tau_p: fall %.6f m vs %.6f m (dt = tau_p/1000), error %.3g; v %.9f vs %.9f\n",
      drop_c, drop_f, drop_c / drop_f - 1.0, tc.back().v, tf.back().v);
  EXPECT_NEAR(drop_c / drop_f, 1.0, 0.01);
  EXPECT_NEAR(tc.back().v / tf.back().v, 1.0, 1e-6);

  // Explicit Euler at the same dt diverges.
  EXPECT_EQ(EulerSettlingGrowth(10.0, DragIntegration::kExplicitEuler, 200), INFINITY);
}

}  // namespace
}  // namespace riser::solver
