// Where the time integration of each part fails, and the guards that keep a run on the stable side
// (docs/stability.md; the charts come from bench/stability_map.cpp):
//  - drag: explicit Euler against the exponential integrator of Eq. (12), linear drag with the
//    analytic solution, and the nonlinear Di Felice law through the single_parcel scene;
//  - DSMC: the modified Nanbu step with and without the sub-cycling guard as eps_s grows at a
//    fixed dt (periodic box, collision counts against kinetic theory);
//  - gas: the CFL boundary of the explicit predictor, the case validator's rule and the solver's
//    guard;
//  - the demo riser: its adaptive step keeps CFL and the collision probability within bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "solver/drag_difelice.h"
#include "solver/errors.h"
#include "solver/fields.h"
#include "solver/gas_solver.h"
#include "solver/parcel_motion.h"
#include "solver/radial_distribution.h"
#include "solver/riser_simulation.h"
#include "solver/scene_box.h"
#include "solver/scene_gas_channel.h"
#include "solver/scene_single_parcel.h"
#include "tests/dsmc_test_box.h"
#include "tests/settling_case.h"

namespace riser::solver {
namespace {

std::string CasePath(const std::string& name) {
  return std::string(RISER_SOURCE_DIR) + "/cases/" + name + ".textproto";
}

v1::Case LoadCase(const std::string& name, const std::vector<std::string>& overrides) {
  const auto r = casespec::ReadCaseWithOverrides(CasePath(name), overrides);
  EXPECT_TRUE(r.ok()) << name << ": " << (r.errors.empty() ? "" : r.errors[0].ToString());
  return r.value;
}

// The violation of rule `id`, or an empty one.
casespec::Violation Find(const std::vector<casespec::Violation>& v, const std::string& id) {
  for (const auto& x : v) {
    if (x.rule_id == id) return x;
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Drag integration.
//
// Linear drag, dv/dt = (u_g - v) / tau + a with tau and a constant. The slip from the terminal
// velocity v_inf = u_g + a tau, w = v - v_inf, obeys dw/dt = -w / tau, so
//   v(t) = v_inf + (v0 - v_inf) e^(-t / tau).
// One explicit Euler step of h = dt / tau gives w1 = w0 + dt (-w0 / tau) = (1 - h) w0: |w| shrinks
// for |1 - h| < 1, i.e. h < 2 (with alternating sign for 1 < h < 2) and grows as |1 - h|^n beyond.
// The exponential step v1 = v0 e^-h + u_g (1 - e^-h) + a tau (1 - e^-h) = v_inf + w0 e^-h is the
// analytic solution at t = dt for any h.
constexpr double kTau = 0.0630;                      // [s], the Stokes time of the Table 1 particle
constexpr double kUg = 2.0;                          // gas velocity [m/s]
constexpr double kA = -9.81 * (1.0 - 1.2 / 1700.0);  // gravity with buoyancy [m/s^2]

struct LinearRun {
  std::vector<double> slip;  // w_n = v_n - v_inf, n = 0 .. steps
  double error = 0;          // |v_n - v(t_n)| / |w0| at the last step
};

LinearRun RunLinear(double h, int steps, DragIntegration scheme) {
  const double v_inf = kUg + kA * kTau;
  const double dt = h * kTau;
  double y = 0, v = 0;
  LinearRun r;
  r.slip.push_back(v - v_inf);
  for (int n = 0; n < steps; ++n) {
    const TranslationStep s = Translate(0, y, 0, v, 0, kUg, 0, kA, 1.0 / kTau, 1.0, dt, scheme);
    y = s.y;
    v = s.v;
    r.slip.push_back(v - v_inf);
  }
  const double exact = v_inf + r.slip[0] * std::exp(-h * steps);
  r.error = std::abs(v - exact) / std::abs(r.slip[0]);
  return r;
}

TEST(DragStability, ExplicitEulerDecaysBelowTwiceTheRelaxationTime) {
  // h = 1.5: amplification 1 - h = -0.5, so |w_n| = 0.5^n |w0| with alternating sign, strictly
  // decreasing. After 10 steps (t = 15 tau) the analytic slip is e^-15 = 3.1e-7 of w0 and Euler's
  // 0.5^10 = 9.77e-4: the error is 0.5^10 - e^-15 of the initial slip.
  const LinearRun r = RunLinear(1.5, 10, DragIntegration::kExplicitEuler);
  for (std::size_t n = 1; n < r.slip.size(); ++n) {
    EXPECT_LT(std::abs(r.slip[n]), std::abs(r.slip[n - 1])) << n;
    EXPECT_LT(r.slip[n] * r.slip[n - 1], 0.0) << n;  // the sign alternates (1 < h < 2)
    EXPECT_NEAR(r.slip[n] / r.slip[n - 1], -0.5, 1e-9) << n;
  }
  std::printf("Euler h = 1.5: error after 15 tau %.4e (0.5^10 - e^-15 = %.4e)\n", r.error,
              std::pow(0.5, 10) - std::exp(-15.0));
  EXPECT_NEAR(r.error, std::pow(0.5, 10) - std::exp(-15.0), 1e-9);
  EXPECT_LT(r.error, 1e-3);
}

TEST(DragStability, ExplicitEulerOscillatesWithGrowingAmplitudeBeyondTwiceTheRelaxationTime) {
  // h = 2.5: amplification -1.5, |w_n| = 1.5^n |w0|: 57.7 |w0| after 10 steps, sign alternating,
  // while the analytic slip has decayed to e^-25.
  const LinearRun r = RunLinear(2.5, 10, DragIntegration::kExplicitEuler);
  for (std::size_t n = 1; n < r.slip.size(); ++n) {
    EXPECT_GT(std::abs(r.slip[n]), std::abs(r.slip[n - 1])) << n;
    EXPECT_LT(r.slip[n] * r.slip[n - 1], 0.0) << n;
    EXPECT_NEAR(r.slip[n] / r.slip[n - 1], -1.5, 1e-9) << n;
  }
  const double growth = std::abs(r.slip.back() / r.slip.front());
  std::printf("Euler h = 2.5: |w_10 / w_0| = %.4f (1.5^10 = %.4f)\n", growth, std::pow(1.5, 10));
  EXPECT_NEAR(growth, std::pow(1.5, 10), 1e-6);
}

TEST(DragStability, ExponentialIntegratorIsExactForLinearDragAtHundredRelaxationTimes) {
  // One and three steps of h = 100: the exponential step is the analytic solution, so the error
  // is rounding (|w0| = 0.62 m/s, v ~ 1.4 m/s: a few 1e-16 relative). Explicit Euler at the same
  // step multiplies the slip by -99 per step.
  for (int steps : {1, 3}) {
    const LinearRun r = RunLinear(100.0, steps, DragIntegration::kExponential);
    EXPECT_LT(r.error, 1e-14) << steps;
  }
  const LinearRun e = RunLinear(100.0, 3, DragIntegration::kExplicitEuler);
  EXPECT_NEAR(std::abs(e.slip.back() / e.slip.front()), 99.0 * 99.0 * 99.0, 1e-3);
}

// 100 m column: at w_t = 0.42 m/s the longest run here (1200 tau_p = 76 s) falls 32 m.
CaseParams SettlingCase(double dt_s, double end_s, DragIntegration scheme) {
  return testing::SettlingCase(dt_s, end_s, scheme, 100.0);
}

TEST(DragStability, NonlinearSettlingExponentialStableAtHundredTauEulerThrownOut) {
  // Table 1 particle settling from rest with the Di Felice law through the scene's driver
  // (ParcelPush, corrector passes included). At dt = 100 tau_p (6.3 s) the exponential step
  // converges on its fixed point, the exact terminal velocity w_t = 0.41812 m/s of Eq. (14)-(16):
  // each step re-evaluates K at the slip it starts from, so the error shrinks by about
  // d ln K / d ln w = 0.4 per step (1.5e-4 after 2 steps, measured); after 12 steps it is below
  // 1e-6.
  const double tau_p = StokesRelaxationTime(1700, 1e-4, 1.5e-5);
  const double wt = TerminalVelocity(1700, 1.2, 1e-4, 1.5e-5, 9.81);
  const auto track =
      RunSingleParcel(SettlingCase(100 * tau_p, 1200 * tau_p, DragIntegration::kExponential));
  ASSERT_EQ(track.size(), 13u);
  std::printf(
      "exponential, dt = 100 tau_p: v = %.9f m/s after 2 steps, %.9f after 12, w_t = %.9f\n",
      -track[2].v, -track.back().v, wt);
  EXPECT_NEAR(-track.back().v / wt, 1.0, 1e-6);
  // Bounded on the way: the first step from rest overshoots by 1.8% (K frozen over a step in which
  // Re grows from 0 to 3.3, corrected twice), every later step is closer to w_t than the last.
  EXPECT_LT(std::abs(-track[1].v / wt - 1.0), 0.02);
  for (std::size_t n = 2; n < track.size(); ++n) {
    EXPECT_LE(std::abs(track[n].v + wt), std::abs(track[n - 1].v + wt) + 1e-15) << n;
  }

  // Explicit Euler's limit at w_t is 1.1351 tau_p (tests/parcel_drag_test.cpp). At 2.5 tau_p the
  // first step from rest gives v = -g' dt = -1.54 m/s (3.7 w_t), where the drag is steeper still,
  // and the error then more than doubles every step with alternating sign: the parcel is thrown
  // out of the 100 m column at hundreds of m/s within a few steps. Nothing non-finite is produced
  // before it leaves, so no runtime check fires: the case validator is the guard
  // (ValidatorRefusesExplicitEulerBeyondItsStepLimit).
  const auto euler =
      RunSingleParcel(SettlingCase(2.5 * tau_p, 400 * tau_p, DragIntegration::kExplicitEuler));
  std::printf("explicit Euler, dt = 2.5 tau_p: left the column after %zu steps at v = %.1f m/s\n",
              euler.size() - 1, euler.back().v);
  ASSERT_GE(euler.size(), 4u);
  EXPECT_LT(euler.size(), 10u);
  for (std::size_t n = 2; n < euler.size(); ++n) {
    const double e1 = euler[n].v + wt, e0 = euler[n - 1].v + wt;
    EXPECT_GT(std::abs(e1), 2.0 * std::abs(e0)) << n;
    EXPECT_LT(e1 * e0, 0.0) << n;
  }
  EXPECT_GT(std::abs(euler.back().v), 100.0);
}

TEST(DragStability, ValidatorRefusesExplicitEulerBeyondItsStepLimit) {
  // The limit 2 m / f'(w_t) = 1.1351 tau_p = 0.07147 s for the single_parcel case (Table 1
  // particle): 0.05 s is accepted, 0.1 s refused with the field, the value and the limit.
  const auto ok = casespec::Validate(
      LoadCase("single_parcel", {"models.drag_integration=EXPLICIT_EULER", "time.fixed_dt_s=0.05",
                                 "time.sample_rate_hz=10"}));
  EXPECT_TRUE(ok.empty()) << ok[0].ToString();
  const auto bad = casespec::Validate(LoadCase(
      "single_parcel",
      {"models.drag_integration=EXPLICIT_EULER", "time.fixed_dt_s=0.1", "time.sample_rate_hz=10"}));
  const casespec::Violation v = Find(bad, "models.drag_integration.step");
  ASSERT_FALSE(v.rule_id.empty());
  std::printf("%s\n", v.ToString().c_str());
  EXPECT_NE(v.ToString().find("models.drag_integration = EXPLICIT_EULER"), std::string::npos);
  EXPECT_NE(v.ToString().find("0.1 s (time.fixed_dt_s) <= 2 m / f'(w_t) = 0.0714"),
            std::string::npos);
  // The exponential integrator has no step limit: the same step is accepted.
  EXPECT_TRUE(casespec::Validate(
                  LoadCase("single_parcel", {"time.fixed_dt_s=0.1", "time.sample_rate_hz=10"}))
                  .empty());
}

// ---------------------------------------------------------------------------------------------
// DSMC in the periodic box.
//
// Elastic smooth Nanbu box (theta stays theta0), 4 x 4 cells of half a mean free path, 400
// parcels per cell, one sub-cell (group = cell), at one fixed dt chosen so that nu0 dt = 0.1 at
// eps_s = 0.05. The per-parcel rate nu = n pi d^2 g0 sqrt(pi theta) grows with eps_s g0(eps_s):
// 0.05 x 1.7536 -> 0.4 x 7.1168, i.e. x32.5, so nu0 dt = 3.25 at eps_s = 0.4. Without the guard
// each parcel collides at most once per step and the count is the kinetic one times
// erf(sqrt(pi) / (2 a)), a ~ nu dt (dsmc_test_box.h): 1.0000 at nu dt = 0.1, 0.30 at 3.25.
struct BoxCount {
  double measured = 0;  // parcel collisions
  double kinetic = 0;   // sum_steps sum_cells N_c nu_c dt
  double clipped = 0;   // the same with each cell's single-step fraction
  double nu0_dt = 0;    // mean kinetic collisions per parcel per step
  DsmcTotals totals;
};

double FixedDt() {
  const CaseParams p = testing::BoxCase(
      0.05, 4, 4, 0.5 * testing::MeanFreePath(0.05, RadialDistributionG0(0.05, 0.63)), 400, 1,
      CollisionScheme::kModifiedNanbu, true, 1.0);
  const double m = static_cast<double>(BoxParcelCount(p));
  return 0.1 / testing::CollisionFrequency(testing::ExpectedPartnerDensityG0(p, m), 1.0);
}

BoxCount CountCollisions(double eps, double dt, int steps, bool subcycling) {
  const double ell = testing::MeanFreePath(eps, RadialDistributionG0(eps, 0.63));
  const CaseParams p =
      testing::BoxCase(eps, 4, 4, 0.5 * ell, 400, 1, CollisionScheme::kModifiedNanbu, true, 1.0);
  DsmcSettings set;
  set.subcycling = subcycling;
  BoxCooling box(p, set);
  BoxCount r;
  for (int s = 0; s < steps; ++s) {
    const double theta = GranularTemperature(box.parcels());
    box.Step(dt);
    r.kinetic += testing::ExpectedStepCollisions(box.dsmc(), p, theta, dt, false);
    r.clipped += testing::ExpectedStepCollisions(box.dsmc(), p, theta, dt, true);
  }
  r.totals = box.dsmc().totals();
  r.measured = static_cast<double>(r.totals.parcel_collisions);
  r.nu0_dt = r.kinetic / (static_cast<double>(box.parcels().size()) * steps);
  std::printf(
      "eps_s %.2f, sub-cycling %s: nu dt = %.3f, measured / kinetic = %.4f, measured / "
      "single-step prediction = %.4f (%g collisions), max guard bound %.3f, sub-cycled %llu, "
      "unguarded %llu cell-steps\n",
      eps, subcycling ? "on " : "off", r.nu0_dt, r.measured / r.kinetic, r.measured / r.clipped,
      r.measured, r.totals.max_guard_probability,
      static_cast<unsigned long long>(r.totals.subcycled_cell_steps),
      static_cast<unsigned long long>(r.totals.unguarded_cell_steps));
  return r;
}

TEST(DsmcStability, SubcyclingKeepsTheKineticCollisionRateAsEpsSGrows) {
  // 6400 parcels x 30 steps: 1.9e4 collisions at nu dt = 0.1 (Poisson sd 0.7%), 6e5 at 3.25
  // (0.13%), plus Nanbu's O(1/N_p) correlation (< 0.5% with groups of 400): tolerance 3%.
  const double dt = FixedDt();
  const BoxCount lo = CountCollisions(0.05, dt, 30, true);
  const BoxCount hi = CountCollisions(0.4, dt, 30, true);
  EXPECT_NEAR(lo.nu0_dt, 0.1, 0.01);
  EXPECT_NEAR(hi.nu0_dt, 3.25, 0.35);
  EXPECT_NEAR(lo.measured / lo.kinetic, 1.0, 0.03);
  EXPECT_NEAR(hi.measured / hi.kinetic, 1.0, 0.03);
  EXPECT_GT(hi.totals.subcycled_cell_steps, 0u);
  EXPECT_LE(hi.totals.max_guard_probability, 0.5);
}

TEST(DsmcStability, WithoutSubcyclingNanbuUndercountsOnceNpPExceedsOne) {
  // Same boxes and dt with the guard's sub-cycling off. At nu dt = 0.1 (N_p P_ik < 1 for all but
  // pairs beyond 10 mean speeds) the count is still kinetic; at nu dt = 3.25 it is clipped to
  // erf(sqrt(pi) / (2 a)) = 0.30 of it, which the per-cell prediction reproduces within 3%.
  const double dt = FixedDt();
  const BoxCount lo = CountCollisions(0.05, dt, 30, false);
  const BoxCount hi = CountCollisions(0.4, dt, 30, false);
  EXPECT_NEAR(lo.measured / lo.kinetic, 1.0, 0.03);
  EXPECT_NEAR(hi.measured / hi.clipped, 1.0, 0.03);
  EXPECT_LT(hi.measured / hi.kinetic, 0.4);
  EXPECT_NEAR(hi.clipped / hi.kinetic, std::erf(std::sqrt(std::numbers::pi) / (2 * 3.25)), 0.05);
  EXPECT_GT(hi.totals.unguarded_cell_steps, 0u);
  EXPECT_EQ(hi.totals.subcycled_cell_steps, 0u);
  EXPECT_GT(hi.totals.max_guard_probability, 1.0);
}

// ---------------------------------------------------------------------------------------------
// Gas step.

TEST(GasStability, ChannelAtTheDefaultCflStaysBounded) {
  // cases/gas_channel (adaptive, cfl 0.5) for 0.5 s: the adaptive step keeps the convective CFL
  // number at most 0.5 and the viscous number at most 0.25 in every step, and the flow stays a
  // developing Poiseuille flow, |v| <= 1.5 U_g x 1.1 (the fully developed peak is 1.5 U_g; the
  // entrance overshoot is a few %).
  const CaseParams p = casespec::ToSolverParams(LoadCase("gas_channel", {"time.end_s=0.5"}));
  GasFields f(GridOfCase(p));
  GasSolver gas(p, f);
  double max_cfl = 0, max_visc = 0;
  double t = 0;
  std::uint64_t step = 0;
  while (t < p.end_time_s) {
    const double dt = gas.CaseDt();
    gas.Step(dt, step++, t);
    t += dt;
    max_cfl = std::max(max_cfl, gas.last_stats().cfl);
    max_visc = std::max(max_visc, gas.last_stats().viscous_number);
  }
  double vmax = 0;
  for (double v : f.v) vmax = std::max(vmax, std::abs(v));
  std::printf("gas channel cfl 0.5: %llu steps, max CFL %.4f, max viscous %.4f, max |v| / U %.4f\n",
              static_cast<unsigned long long>(step), max_cfl, max_visc,
              vmax / p.superficial_velocity);
  EXPECT_LE(max_cfl, 0.5 + 1e-12);
  EXPECT_LE(max_visc, 0.25 + 1e-12);
  EXPECT_LT(vmax, 1.65 * p.superficial_velocity);
}

TEST(GasStability, FixedStepBeyondCflIsRefusedByTheValidatorAndStoppedByTheSolver) {
  // cases/gas_channel with U_g = 1 m/s (convection-dominated: the viscous number is 0.04 at
  // CFL 1) and a fixed dt = 3 dy / U_g = 4.6875e-3 s (dy = 0.2 m / 128 = 1.5625e-3 m).
  //  - Validator: U_ref = 1.5 U_g (Poiseuille peak) over min(dx, dy) = dx = 6.25e-4 m gives
  //    1.5 x 1 x 4.6875e-3 / 6.25e-4 = 11.25 > 1: rule time.fixed_dt_s.cfl.
  //  - Solver (validation bypassed): the first step's convective rate is the inlet speed
  //    U_g / dy = 640 /s, CFL 3 > 1: DivergenceError before anything is computed, naming the CFL
  //    number, the limit and the step.
  const std::vector<std::string> set = {"gas.superficial_velocity_m_s=1",
                                        "time.fixed_dt_s=4.6875e-3"};
  const v1::Case c = LoadCase("gas_channel", set);
  const casespec::Violation v = Find(casespec::Validate(c), "time.fixed_dt_s.cfl");
  ASSERT_FALSE(v.rule_id.empty());
  std::printf("%s\n", v.ToString().c_str());
  EXPECT_NE(v.ToString().find("time.fixed_dt_s = 0.0046875: gives a CFL number 11.25"),
            std::string::npos);
  const CaseParams p = casespec::ToSolverParams(c);
  GasFields f(GridOfCase(p));
  GasSolver gas(p, f);
  try {
    gas.Step(gas.CaseDt(), 0, 0.0);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string what = e.what();
    std::printf("solver: %s (step %llu)\n", what.c_str(),
                static_cast<unsigned long long>(e.step()));
    EXPECT_NE(what.find("convective CFL number of 3,"), std::string::npos) << what;
    EXPECT_NE(what.find("above the stability limit 1"), std::string::npos) << what;
    EXPECT_EQ(e.step(), 0u);
  }
  for (double x : f.v) EXPECT_TRUE(std::isfinite(x));
}

// The channel at U_g = 1 m/s with a fixed dt = cfl dy / (1.5 U_g) (the Courant number of the
// Poiseuille peak) and the solver's step check off: steps until a DivergenceError, or `steps`.
std::uint64_t UnguardedChannelSteps(double cfl, int steps, std::string* reason) {
  CaseParams p =
      casespec::ToSolverParams(LoadCase("gas_channel", {"gas.superficial_velocity_m_s=1"}));
  p.adaptive_dt = false;
  p.fixed_dt_s = cfl * (p.height_m / p.ny) / (1.5 * p.superficial_velocity);
  GasSolverOptions opt;
  opt.enforce_step_limits = false;
  GasFields f(GridOfCase(p));
  GasSolver gas(p, f, opt);
  std::uint64_t s = 0;
  try {
    for (; s < static_cast<std::uint64_t>(steps); ++s) gas.Step(p.fixed_dt_s, s, s * p.fixed_dt_s);
  } catch (const DivergenceError& e) {
    *reason = e.what();
  }
  return s;
}

TEST(GasStability, UnguardedPredictorBlowsUpBeyondCflOne) {
  // Forward Euler with the donor-cell blend gamma = min(1, Courant) is full upwind above Courant 1,
  // whose amplification at the grid scale is |1 - 2c| > 1: at c = 2 (dt = 2 dy / (1.5 U_g)) the
  // channel diverges within tens of steps and the velocity bound or the non-finite check stops
  // it; at c = 0.9 it stays bounded for 400 steps (one flow-through H / U_g = 0.2 s is 213 steps).
  std::string reason;
  EXPECT_EQ(UnguardedChannelSteps(0.9, 400, &reason), 400u) << reason;
  std::string why;
  const std::uint64_t n = UnguardedChannelSteps(2.0, 400, &why);
  std::printf("unguarded channel, CFL 2: stopped after %llu steps: %s\n",
              static_cast<unsigned long long>(n), why.c_str());
  EXPECT_LT(n, 400u);
  EXPECT_TRUE(why.find("gas velocity") != std::string::npos ||
              why.find("non-finite") != std::string::npos)
      << why;
}

// ---------------------------------------------------------------------------------------------
// The case switch models.unguarded_stability_study (stability studies through the service,
// tools/stability_service.py): the same three guards lifted from the case, divergence still
// detected.

TEST(StabilityStudy, CaseSwitchLiftsTheGasStepCheckAndTheVelocityBoundStillStopsTheRun) {
  // The channel of FixedStepBeyondCflIsRefusedByTheValidatorAndStoppedByTheSolver (CFL 3 at the
  // inlet, 11.25 by the validator's estimate) with the switch: the validator only warns, the
  // solver computes the step, and the blow-up of full upwind at Courant 3 (|1 - 2c| = 5 per step
  // at the grid scale) reaches the velocity bound 100 U_g within tens of steps.
  const v1::Case c =
      LoadCase("gas_channel", {"gas.superficial_velocity_m_s=1", "time.fixed_dt_s=4.6875e-3",
                               "models.unguarded_stability_study=true"});
  std::vector<casespec::Violation> warnings;
  const auto errors = casespec::Validate(c, nullptr, &warnings);
  EXPECT_TRUE(errors.empty()) << errors[0].ToString();
  ASSERT_FALSE(Find(warnings, "time.fixed_dt_s.cfl").rule_id.empty());
  const CaseParams p = casespec::ToSolverParams(c);
  ASSERT_TRUE(p.models.unguarded_stability_study);
  GasFields f(GridOfCase(p));
  GasSolver gas(p, f);  // default options: the case lifts the check
  std::uint64_t s = 0;
  std::string why;
  try {
    for (; s < 400; ++s) gas.Step(p.fixed_dt_s, s, s * p.fixed_dt_s);
  } catch (const DivergenceError& e) {
    why = e.what();
  }
  std::printf("study switch, channel at CFL 3: stopped at step %llu: %s\n",
              static_cast<unsigned long long>(s), why.c_str());
  EXPECT_GT(s, 0u);  // step 0 was computed, not refused
  EXPECT_LT(s, 400u);
  EXPECT_EQ(why.find("CFL number"), std::string::npos) << why;
  EXPECT_TRUE(why.find("gas velocity") != std::string::npos ||
              why.find("non-finite") != std::string::npos)
      << why;
}

TEST(StabilityStudy, CaseSwitchTurnsDsmcSubcyclingOff) {
  // The eps_s = 0.4 box of WithoutSubcyclingNanbuUndercountsOnceNpPExceedsOne (nu dt = 3.25) with
  // default DsmcSettings and the switch in the case: no cell-step is sub-cycled and the count is
  // Nanbu's single-step clip, erf(sqrt(pi) / (2 a)) ~ 0.30 of kinetic theory (< 0.4).
  const double dt = FixedDt();
  const double eps = 0.4;
  const double ell = testing::MeanFreePath(eps, RadialDistributionG0(eps, 0.63));
  CaseParams p =
      testing::BoxCase(eps, 4, 4, 0.5 * ell, 400, 1, CollisionScheme::kModifiedNanbu, true, 1.0);
  p.models.unguarded_stability_study = true;
  BoxCooling box(p);
  double kinetic = 0;
  for (int s = 0; s < 10; ++s) {
    const double theta = GranularTemperature(box.parcels());
    box.Step(dt);
    kinetic += testing::ExpectedStepCollisions(box.dsmc(), p, theta, dt, false);
  }
  const DsmcTotals& t = box.dsmc().totals();
  EXPECT_EQ(t.subcycled_cell_steps, 0u);
  EXPECT_GT(t.unguarded_cell_steps, 0u);
  EXPECT_LT(static_cast<double>(t.parcel_collisions) / kinetic, 0.4);
}

TEST(StabilityStudy, CaseSwitchStopsADivergingSingleParcelAtItsSpeedBound) {
  // Explicit Euler at 2.5 tau_p (the validator's limit is 1.1351 tau_p): without the switch the
  // parcel leaves the column at > 100 m/s (NonlinearSettlingExponentialStableAtHundredTauEuler-
  // ThrownOut); with it the scene stops the run once the speed exceeds 100 max(w_t, 0, 1 m/s) =
  // 100 m/s, naming the bound, the scheme and dt / tau_p. The error more than doubles per step
  // from 3.7 w_t = 1.54 m/s: 100 m/s within 2-9 steps.
  const double tau_p = StokesRelaxationTime(1700, 1e-4, 1.5e-5);
  CaseParams c =
      testing::SettlingCase(2.5 * tau_p, 400 * tau_p, DragIntegration::kExplicitEuler, 100.0);
  c.models.unguarded_stability_study = true;
  try {
    RunSingleParcel(c);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string what = e.what();
    std::printf("study switch, Euler at 2.5 tau_p: %s\n", what.c_str());
    EXPECT_NE(what.find("exceeds the bound 100 m/s"), std::string::npos) << what;
    EXPECT_NE(what.find("EXPLICIT_EULER at dt"), std::string::npos) << what;
    EXPECT_NE(what.find("= 2.5 tau_p"), std::string::npos) << what;
    EXPECT_GE(e.step(), 2u);
    EXPECT_LT(e.step(), 10u);
  }
  // The exponential step at the same dt settles to w_t: the bound never fires.
  c.models.drag_integration = DragIntegration::kExponential;
  const auto track = RunSingleParcel(c);
  EXPECT_EQ(track.size(), 161u);  // 400 tau_p / 2.5 tau_p = 160 steps and t = 0
}

// ---------------------------------------------------------------------------------------------
// The default run.

TEST(RiserStability, DemoRiserAdaptiveStepKeepsCflAndCollisionProbabilityWithinBounds) {
  // cases/riser_demo (adaptive, cfl 0.5, dt_max 2e-4 s) for 400 steps (0.08 s; the first parcels
  // have risen 8 cm through the dense inlet region, eps_s ~ 0.03): every gas step has CFL <= 0.5
  // and viscous number <= 0.25, no parcel crosses more than 0.5 cells per step, and the DSMC
  // guard's bound on P_i never exceeds 0.5 (sub-cycling does the rest if it would).
  const CaseParams p = casespec::ToSolverParams(LoadCase("riser_demo", {}));
  RiserSimulation sim(p);
  double max_cfl = 0, max_visc = 0, max_parcel_cells = 0;
  for (int s = 0; s < 400; ++s) {
    const double dt = sim.NextDt();
    const Parcels& q = sim.parcels();
    const double dx = p.width_m / p.nx, dy = p.height_m / p.ny;
    for (std::size_t k = 0; k < q.size(); ++k) {  // the velocities the step starts from
      max_parcel_cells = std::max(max_parcel_cells, std::abs(q.u[k]) * dt / dx);
      max_parcel_cells = std::max(max_parcel_cells, std::abs(q.v[k]) * dt / dy);
    }
    sim.Step(dt);
    max_cfl = std::max(max_cfl, sim.gas().last_stats().cfl);
    max_visc = std::max(max_visc, sim.gas().last_stats().viscous_number);
  }
  const DsmcTotals& d = sim.dsmc().totals();
  std::printf(
      "riser_demo 400 steps (t = %.4f s, %zu parcels): max gas CFL %.4f, viscous %.4f, parcel "
      "cells/step %.4f, max guard bound on P_i %.3g, sub-cycled %llu of %llu cell-steps\n",
      sim.time_s(), sim.parcels().size(), max_cfl, max_visc, max_parcel_cells,
      d.max_guard_probability, static_cast<unsigned long long>(d.subcycled_cell_steps),
      static_cast<unsigned long long>(d.active_cell_steps));
  EXPECT_LE(max_cfl, p.cfl + 1e-12);
  EXPECT_LE(max_visc, 0.5 * p.cfl + 1e-12);
  EXPECT_LE(max_parcel_cells, p.cfl + 1e-12);
  EXPECT_GT(d.active_cell_steps, 0u);
  EXPECT_LE(d.max_guard_probability, DsmcSettings{}.probability_bound);
}

}  // namespace
}  // namespace riser::solver
