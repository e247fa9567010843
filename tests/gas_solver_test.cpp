// GasSolver verification: spatial convergence on analytic flows, continuity and momentum balance
// with a prescribed non-uniform eps_g and drag source, divergence guards, pressure solvers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "gas_test_util.h"
#include "solver/errors.h"
#include "solver/gas_pressure.h"
#include "solver/gas_solver.h"
#include "solver/scene_gas_channel.h"

namespace riser::solver {
namespace {

using testing::DirectPressure;
using testing::MakeGrid;

// ---------------------------------------------------------------------------------------------
// Plane Poiseuille flow driven by a uniform body force: walls in x, periodic in y (gravity is then
// dropped, gas_solver.h), drag_y = -f so the gas feels +f. Steady: mu v'' = -f,
// v(x) = f x (W - x) / (2 mu). The discrete steady solution is v_i = a [x_i (x_i - W) - dx^2/4],
// a = -f / (2 mu) (gas_channel_test.cpp), i.e. a uniform error f dx^2 / (8 mu): order exactly 2.
double PoiseuilleError(int nx) {
  const double w = 0.01, f = 1.0, mu = 1e-3;
  CaseParams p;
  p.scene = Scene::kGasChannel;
  p.rho_g = 1.0;
  p.mu_g = mu;
  p.models.les = false;
  p.cfl = 0.9;
  GasFields fields(MakeGrid(nx, 4, w, w, false, true));
  std::fill(fields.drag_y.begin(), fields.drag_y.end(), -f);
  GasSolver gas(p, fields);
  // nu (pi / W)^2 = 98.7 /s is the slowest decay; 0.3 s leaves exp(-30) = 1e-13 of the start.
  double t = 0;
  std::uint64_t n = 0;
  while (t < 0.3) {
    const double dt = gas.StableDt();
    gas.Step(dt, n++, t);
    t += dt;
  }
  double err = 0;
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = fields.grid.xc(i);
      const double exact = f * x * (w - x) / (2 * mu);
      err = std::max(err, std::abs(fields.v[fields.v_index(i, j)] - exact));
    }
  }
  return err;
}

TEST(Gas, PoiseuilleSecondOrderConvergence) {
  // Expected errors f dx^2 / (8 mu) = 1.953e-4, 4.883e-5, 1.221e-5 m/s for nx = 8, 16, 32
  // (v_max = f W^2 / (8 mu) = 0.0125 m/s); observed order log2(e_h / e_h/2) = 2.
  const double e8 = PoiseuilleError(8), e16 = PoiseuilleError(16), e32 = PoiseuilleError(32);
  const double order1 = std::log2(e8 / e16), order2 = std::log2(e16 / e32);
  RecordProperty("observed_order", std::to_string(order2));
  std::printf("Poiseuille L_inf errors %.4e %.4e %.4e, observed order %.4f %.4f\n", e8, e16, e32,
              order1, order2);
  EXPECT_NEAR(e8, 1.0 * 0.01 * 0.01 / 64 / (8 * 1e-3), 1e-3 * e8);
  EXPECT_NEAR(order1, 2.0, 0.05);
  EXPECT_NEAR(order2, 2.0, 0.05);
}

// ---------------------------------------------------------------------------------------------
// Taylor-Green vortex in the periodic box [0, 1]^2, k = 2 pi, U0 = 1 m/s, nu = 0.01 m^2/s:
//   u = -U0 cos(kx) sin(ky) F(t), v = U0 sin(kx) cos(ky) F(t), F = exp(-2 nu k^2 t),
// an exact Navier-Stokes solution in which convection is balanced by the pressure, so it tests
// the convective fluxes, the projection and the viscous term together. dt = 2 dx^2 keeps the
// O(dt) errors of Euler and of the donor-cell blend at the order of the O(dx^2) spatial error.
double TaylorGreenError(int n) {
  const double k = 2 * std::numbers::pi, nu = 0.01, t_end = 0.1;
  CaseParams p;
  p.scene = Scene::kPeriodicBox;
  p.rho_g = 1.0;
  p.mu_g = nu;
  p.models.les = false;
  p.adaptive_dt = false;
  GasFields f(MakeGrid(n, n, 1.0, 1.0, true, true));
  const double h = 1.0 / n;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i <= n; ++i)
      f.u[f.u_index(i, j)] = -std::cos(k * i * h) * std::sin(k * (j + 0.5) * h);
  }
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i < n; ++i)
      f.v[f.v_index(i, j)] = std::sin(k * (i + 0.5) * h) * std::cos(k * j * h);
  }
  GasSolver gas(p, f);
  const int steps = static_cast<int>(std::lround(t_end / (2 * h * h)));
  const double dt = t_end / steps;
  for (int s = 0; s < steps; ++s) gas.Step(dt, static_cast<std::uint64_t>(s), s * dt);
  const double decay = std::exp(-2 * nu * k * k * t_end);
  double err = 0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double exact = -std::cos(k * i * h) * std::sin(k * (j + 0.5) * h) * decay;
      err = std::max(err, std::abs(f.u[f.u_index(i, j)] - exact));
    }
  }
  return err;
}

TEST(Gas, TaylorGreenSecondOrderConvergence) {
  const double e16 = TaylorGreenError(16), e32 = TaylorGreenError(32), e64 = TaylorGreenError(64);
  const double order1 = std::log2(e16 / e32), order2 = std::log2(e32 / e64);
  RecordProperty("observed_order", std::to_string(order2));
  std::printf("Taylor-Green L_inf errors %.4e %.4e %.4e, observed order %.4f %.4f\n", e16, e32, e64,
              order1, order2);
  // Measured: 8.02e-3, 2.26e-3, 5.69e-4 m/s (U0 = 1 m/s): orders 1.83 and 1.99.
  EXPECT_GT(order1, 1.75);
  EXPECT_GT(order2, 1.9);
}

// ---------------------------------------------------------------------------------------------
// Channel with a prescribed, non-uniform, steady void fraction and drag source.
CaseParams BalanceCase() {
  CaseParams p;
  p.scene = Scene::kGasChannel;
  p.width_m = 0.01;
  p.height_m = 0.05;
  p.nx = 16;
  p.ny = 40;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 0.5;  // Re = 400: convection matters
  p.outlet_pressure_pa = 0.0;
  p.models.les = false;
  p.cfl = 0.5;
  p.end_time_s = 5.0;
  return p;
}

void FillBalanceSources(GasFields& f, double s0) {
  const Grid& g = f.grid;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double sx = std::sin(std::numbers::pi * g.xc(i) / g.width_m);
      const double sy = std::sin(std::numbers::pi * g.yc(j) / g.height_m);
      f.eps_g[g.cell(i, j)] = 1.0 - 0.15 * sx * sy;  // 0.85 .. 1
      f.drag_y[g.cell(i, j)] = s0;                   // particles pushed up, gas pushed down
      f.drag_x[g.cell(i, j)] = 0.5 * s0 * std::cos(2 * std::numbers::pi * g.yc(j) / g.height_m);
    }
  }
}

TEST(Gas, VariableVoidFractionMomentumBalanceCloses) {
  // y-momentum of Eq. (7) integrated over the control volume between the first and the last row
  // of cell centres (y = dy/2 .. H - dy/2), steady:
  //   M_top - M_bottom = P + G + D + T_wall + T_normal, with
  //   M = sum_i rho eps v^2 dx           (momentum flux through a row of cell centres)
  //   P = -int eps dp/dy dA              (eps-weighted pressure force, Eq. 7)
  //   G = -rho g int eps dA              (gas weight)
  //   D = -int S_y dA = -S0 W L          (reaction of the drag on the particles, Eq. 10)
  //   T_wall = -int (mu dv/dx|_0 - mu dv/dx|_W) dy   (wall shear, Eq. 8)
  //   T_normal = sum_i tau_yy dx |_top - |_bottom    (normal viscous stress, Eq. 8)
  // The fluxes of the scheme are conservative, so the residual is the O(h^2) continuity term of
  // the advective form plus the donor-cell part of M: a sign error in S, or a missing eps in the
  // pressure term, would leave 2 |D| = 2.9e-3 N/m or |P (1 - 1/eps)| ~ 1e-4 N/m.
  const CaseParams p = BalanceCase();
  GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
  const double s0 = 3.0;  // N/m^3, a quarter of the gas weight rho g = 11.8 N/m^3
  FillBalanceSources(f, s0);
  GasChannelOptions o;
  o.steady_tolerance = 1e-8;
  const GasChannelResult r = RunGasChannel(p, f, o);
  ASSERT_TRUE(r.steady);
  const Grid& g = f.grid;
  const double dx = g.dx(), dy = g.dy(), rho = p.rho_g, mu = p.mu_g;
  auto eps = [&](int i, int j) { return f.eps_g[g.cell(i, j)]; };
  auto vc = [&](int i, int j) { return 0.5 * (f.v[f.v_index(i, j)] + f.v[f.v_index(i, j + 1)]); };
  auto flux = [&](int j) {
    double m = 0;
    for (int i = 0; i < g.nx; ++i) m += rho * eps(i, j) * vc(i, j) * vc(i, j) * dx;
    return m;
  };
  auto tau_yy = [&](int j) {
    double t = 0;
    for (int i = 0; i < g.nx; ++i) {
      const double dvdy = (f.v[f.v_index(i, j + 1)] - f.v[f.v_index(i, j)]) / dy;
      const double dudx = (f.u[f.u_index(i + 1, j)] - f.u[f.u_index(i, j)]) / dx;
      t += (2 * mu * dvdy - 2.0 / 3.0 * mu * (dudx + dvdy)) * dx;
    }
    return t;
  };
  double P = 0, G = 0, D = 0, Tw = 0;
  for (int j = 1; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double ef = 0.5 * (eps(i, j - 1) + eps(i, j));
      P -= ef * (f.p[g.cell(i, j)] - f.p[g.cell(i, j - 1)]) / dy * dx * dy;
      G -= rho * p.gravity * ef * dx * dy;
      D -= s0 * dx * dy;
    }
    // No slip with the mirrored ghost: dv/dx = 2 v_0 / dx at x = 0, -2 v_{nx-1} / dx at x = W.
    Tw -= (2 * mu * f.v[f.v_index(0, j)] / dx + 2 * mu * f.v[f.v_index(g.nx - 1, j)] / dx) * dy;
  }
  const double Tn = tau_yy(g.ny - 1) - tau_yy(0);
  const double M = flux(g.ny - 1) - flux(0);
  const double residual = M - (P + G + D + Tw + Tn);
  std::printf("balance [N/m]: M %.6e P %.6e G %.6e D %.6e Tw %.6e Tn %.6e residual %.3e\n", M, P, G,
              D, Tw, Tn, residual);
  RecordProperty("momentum_residual_n_per_m", std::to_string(residual));
  EXPECT_NEAR(D, -s0 * p.width_m * (p.height_m - dy), 1e-15);
  // Measured: residual -2.76e-6 N/m, 0.1% of |D| + |T_wall| + |M| = 2.86e-3 N/m.
  EXPECT_LT(std::abs(residual), 0.005 * (std::abs(D) + std::abs(Tw) + std::abs(M)));
}

TEST(Gas, TimeVaryingVoidFractionConservesGasMass) {
  // eps_g changes every step (a bump breathing at 20 Hz). Eq. (6) discretely:
  //   sum_c (eps^{n+1} - eps^n) dA rho = dt (inflow - outflow),
  // to the pressure solve's residual, and every cell's continuity residual is below tolerance.
  CaseParams p = BalanceCase();
  GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
  FillBalanceSources(f, 1.0);
  const std::vector<double> eps0 = f.eps_g;
  GasSolver gas(p, f);
  const Grid& g = f.grid;
  double t = 0;
  double worst_mass = 0, worst_div = 0;
  for (std::uint64_t n = 0; n < 200; ++n) {
    const double dt = gas.StableDt();
    std::vector<double> before = f.eps_g;
    for (std::size_t c = 0; c < f.eps_g.size(); ++c) {
      f.eps_g[c] =
          1.0 - (1.0 - eps0[c]) * (1.0 + 0.5 * std::sin(2 * std::numbers::pi * 20 * (t + dt)));
    }
    gas.Step(dt, n, t);
    t += dt;
    double dm = 0;
    for (std::size_t c = 0; c < f.eps_g.size(); ++c)
      dm += (f.eps_g[c] - before[c]) * g.dx() * g.dy();
    dm *= p.rho_g;
    const GasStepStats& s = gas.last_stats();
    const double net = dt * (s.inflow_kg_s_m - s.outflow_kg_s_m);
    worst_mass = std::max(worst_mass, std::abs(dm - net) / (dt * s.inflow_kg_s_m));
    worst_div = std::max(worst_div, s.divergence_linf * g.dy() / p.superficial_velocity);
  }
  std::printf(
      "time-varying eps: worst mass error %.3e of the step's inflow, worst cell residual %.3e\n",
      worst_mass, worst_div);
  EXPECT_LT(worst_mass, 1e-10);
  EXPECT_LT(worst_div, 1e-10);
}

// ---------------------------------------------------------------------------------------------
// Stability guards.

TEST(Gas, FixedDtAboveCflFailsWithCflMessage) {
  // Riser inlet U = 4.9 m/s on the Table 1 grid (dy = 1/150 m): the CFL limit is
  // dt = dy / U = 1.36e-3 s; 0.1 s is 73 times that.
  CaseParams p;
  p.scene = Scene::kRiser;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 4.9;
  p.adaptive_dt = false;
  p.fixed_dt_s = 0.1;
  GasFields f(MakeGrid(40, 150, 0.08, 1.0, false, false));
  GasSolver gas(p, f);
  try {
    gas.Step(gas.CaseDt(), 7, 0.25);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("CFL number of 73.5"), std::string::npos) << what;
    EXPECT_NE(what.find("limit 1"), std::string::npos) << what;
    EXPECT_NE(what.find("adaptive time stepping is off"), std::string::npos) << what;
    EXPECT_EQ(e.step(), 7u);
    EXPECT_EQ(e.time_s(), 0.25);
  }
  for (double x : f.v) EXPECT_TRUE(std::isfinite(x));
}

TEST(Gas, NonFiniteDragStopsRunWithReason) {
  CaseParams p = BalanceCase();
  GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
  f.drag_y[f.grid.cell(3, 5)] = std::nan("");
  GasSolver gas(p, f);
  try {
    gas.Step(gas.StableDt(), 0, 0.0);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite interphase source S_p-g = (0, nan)"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("cell (3, 5)"), std::string::npos) << e.what();
  }
}

TEST(Gas, UnboundedVelocityStopsRun) {
  // A drag reaction of -1e7 N/m^3 accelerates the gas by 1e7 / 1.2 m/s^2: past the bound of
  // 100 x max(0.5, 1) = 100 m/s within one step of ~1e-3 s.
  CaseParams p = BalanceCase();
  GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
  std::fill(f.drag_x.begin(), f.drag_x.end(), 0.0);
  for (int j = 0; j < p.ny; ++j) f.drag_x[f.grid.cell(8, j)] = -1e7;
  GasSolver gas(p, f);
  EXPECT_DOUBLE_EQ(gas.velocity_limit(), 100.0);
  try {
    gas.Step(gas.StableDt(), 3, 0.1);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the bound 100 m/s"), std::string::npos)
        << e.what();
  }
}

TEST(Gas, PressureNonConvergenceStopsRunWithResidual) {
  CaseParams p = BalanceCase();
  GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
  FillBalanceSources(f, 1.0);
  GasSolverOptions o;
  o.pressure_method = PressureMethod::kCgDiagonal;
  o.pressure_max_iterations = 2;
  GasSolver gas(p, f, o);
  try {
    gas.Step(gas.StableDt(), 0, 0.0);
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("pressure solve did not converge: continuity residual"), std::string::npos)
        << what;
    EXPECT_NE(what.find("after 2 iterations"), std::string::npos) << what;
  }
}

TEST(Gas, PressureSolversAgree) {
  // The six methods solve the same system: after one step from the same state the velocities
  // agree to the CG tolerance (1e-10 relative residual, condition number ~ (ny)^2).
  CaseParams p = BalanceCase();
  std::vector<std::vector<double>> v;
  for (PressureMethod m : {PressureMethod::kLdlt, PressureMethod::kCgIncompleteCholesky,
                           PressureMethod::kCgDiagonal, PressureMethod::kCgLaggedLdlt,
                           PressureMethod::kCgSeparable, PressureMethod::kCgMultigrid}) {
    GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
    FillBalanceSources(f, 1.0);
    GasSolverOptions o;
    o.pressure_method = m;
    GasSolver gas(p, f, o);
    gas.InitializeUniformFlow();
    for (std::uint64_t n = 0; n < 3; ++n) gas.Step(1e-4, n, n * 1e-4);
    v.push_back(f.v);
  }
  for (std::size_t k = 0; k < v[0].size(); ++k) {
    EXPECT_NEAR(v[1][k], v[0][k], 1e-7);
    EXPECT_NEAR(v[2][k], v[0][k], 1e-7);
    EXPECT_NEAR(v[3][k], v[0][k], 1e-7);
    EXPECT_NEAR(v[4][k], v[0][k], 1e-7);
    EXPECT_NEAR(v[5][k], v[0][k], 1e-7);
  }
}

TEST(Gas, StableDtFromCflAndViscousLimitWithinCaseBounds) {
  // Riser at rest with the inlet at U = 4.9 m/s, eps = 1, dx = 2 mm, dy = 1/150 m:
  //   convective: cfl / (U / dy) = 0.5 / 735 = 6.803e-4 s;
  //   viscous: cfl * 0.5 / (nu (1/dx^2 + 1/dy^2)) = 0.25 / (1.25e-5 * 272500) = 0.0734 s.
  CaseParams p;
  p.scene = Scene::kRiser;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 4.9;
  p.cfl = 0.5;
  GasFields f(MakeGrid(40, 150, 0.08, 1.0, false, false));
  GasSolver a(p, f);
  EXPECT_NEAR(a.StableDt(), 0.5 / (4.9 * 150), 1e-12);
  p.dt_max_s = 1e-4;
  EXPECT_DOUBLE_EQ(GasSolver(p, f).StableDt(), 1e-4);
  p.dt_max_s = 0;
  p.dt_min_s = 2e-3;
  EXPECT_DOUBLE_EQ(GasSolver(p, f).StableDt(), 2e-3);
  // dt_min above the CFL limit (1.36e-3 s): the step refuses instead of going unstable.
  GasSolver c(p, f);
  EXPECT_THROW(c.Step(c.CaseDt(), 0, 0.0), DivergenceError);
}

TEST(Gas, RiserGasAloneWithLesStaysBoundedAndConservesMass) {
  // The Table 1 riser without particles: 0.08 m x 1 m, 40 x 150 cells, U = 4.9 m/s,
  // Re = rho U W / mu = 31360, LES on, from rest (the paper's initial state), 0.25 s (1.2
  // flow-through times, ~550 steps at dt ~ 4.6e-4 s from the CFL limit).
  CaseParams p;
  p.scene = Scene::kRiser;
  p.width_m = 0.08;
  p.height_m = 1.0;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 4.9;
  p.outlet_pressure_pa = 101325.0;
  p.les_cv = 0.05;
  p.models.les = true;
  p.cfl = 0.5;
  GasFields f(MakeGrid(40, 150, 0.08, 1.0, false, false));
  GasSolver gas(p, f);
  double t = 0;
  std::uint64_t n = 0;
  double worst_div = 0;
  while (t < 0.25) {
    const double dt = gas.StableDt();
    gas.Step(dt, n++, t);
    t += dt;
    worst_div = std::max(worst_div, gas.last_stats().divergence_linf * f.grid.dy() / 4.9);
  }
  const GasStepStats& s = gas.last_stats();
  double vmax = 0, mu_t_max = 0;
  for (double v : f.v) vmax = std::max(vmax, std::abs(v));
  for (double m : f.mu_t) mu_t_max = std::max(mu_t_max, m);
  std::printf(
      "riser gas alone: %llu steps, dt %.3e s, v_max %.3f m/s, mu_t max %.3e Pa s, "
      "out/in - 1 = %.2e, worst cell residual %.2e\n",
      static_cast<unsigned long long>(n), s.dt_s, vmax, mu_t_max,
      s.outflow_kg_s_m / s.inflow_kg_s_m - 1, worst_div);
  EXPECT_NEAR(s.inflow_kg_s_m, 1.2 * 4.9 * 0.08, 1e-12);
  EXPECT_LT(std::abs(s.outflow_kg_s_m / s.inflow_kg_s_m - 1), 1e-10);
  EXPECT_LT(worst_div, 1e-10);
  EXPECT_LT(vmax, 2.0 * 4.9);  // developing channel flow: the core speeds up by < 50%
  EXPECT_GT(mu_t_max, 0.0);    // wall shear layers
}

TEST(Gas, VoidFractionChangeActsAsMassSourceUnlessReset) {
  // eps_g drops from 1 to 0.9 everywhere between construction and the first step. Taken as a
  // change over that step, Eq. (6) makes the gas leave: outflow - inflow = rho 0.1 W H / dt.
  // After ResetVoidFractionReference() it is the initial state: outflow = inflow.
  CaseParams p = BalanceCase();
  for (bool reset : {false, true}) {
    GasFields f(MakeGrid(p.nx, p.ny, p.width_m, p.height_m, false, false));
    GasSolver gas(p, f);
    std::fill(f.eps_g.begin(), f.eps_g.end(), 0.9);
    if (reset) gas.ResetVoidFractionReference();
    gas.InitializeUniformFlow();
    const double dt = gas.StableDt();
    gas.Step(dt, 0, 0.0);
    const GasStepStats& s = gas.last_stats();
    const double expected = reset ? 0.0 : p.rho_g * 0.1 * p.width_m * p.height_m / dt;
    EXPECT_NEAR(s.outflow_kg_s_m - s.inflow_kg_s_m, expected, 1e-9 * (expected + s.inflow_kg_s_m));
  }
}

TEST(Gas, PeriodicBoxKeepsDuplicateFacesEqualAndMomentum) {
  // Periodic in x and y: u face nx is face 0 and v face ny is face 0. A uniform drag reaction
  // -S on the gas with eps = 1 changes the mean velocity by -S dt / (eps rho) per step exactly
  // (no walls, the periodic pressure exerts no net force when eps is uniform).
  CaseParams p;
  p.scene = Scene::kPeriodicBox;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.adaptive_dt = false;
  GasFields f(MakeGrid(8, 8, 0.01, 0.01, false, false));  // the scene forces periodicity
  std::fill(f.drag_x.begin(), f.drag_x.end(), 0.6);
  std::fill(f.drag_y.begin(), f.drag_y.end(), -1.2);
  GasSolver gas(p, f);
  EXPECT_TRUE(gas.periodic_x());
  EXPECT_TRUE(gas.periodic_y());
  for (std::uint64_t n = 0; n < 10; ++n) gas.Step(1e-3, n, n * 1e-3);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(f.u[f.u_index(8, j)], f.u[f.u_index(0, j)]);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(f.v[f.v_index(i, 8)], f.v[f.v_index(i, 0)]);
  // 10 steps of 1 ms: du = -0.6 / 1.2 * 0.01 = -5e-3 m/s, dv = +1.2 / 1.2 * 0.01 = 1e-2 m/s.
  for (double u : f.u) EXPECT_NEAR(u, -5e-3, 1e-12);
  for (double v : f.v) EXPECT_NEAR(v, 1e-2, 1e-12);
}

}  // namespace
}  // namespace riser::solver

namespace riser::solver {
namespace {

// The lagged-LDLT pressure solve refactorises by the amortised rule of GasPressureSystem: the
// iterations beyond the single one an exact factor needs are charged to the factor's age, and the
// solve after the charge reaches kFactorizationCostIterations refactorises (or the solve after one
// needing more than kLaggedRefactorIterations). With eps_g fixed the factor stays exact: every
// solve takes one iteration and none refactorises. A restored state continues the same schedule.
TEST(GasPressure, LaggedFactorIsRenewedOnceStaleIterationsPayForAFactorization) {
  const Grid g = testing::MakeGrid(20, 60, 0.04, 0.3, false, false);
  const auto eps_at = [&](double phase) {
    std::vector<double> e(g.cells());
    for (int j = 0; j < g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        e[g.cell(i, j)] = 0.8 + 0.15 * std::sin(0.4 * j - phase) * std::cos(0.3 * i + phase);
      }
    }
    return e;
  };
  Eigen::VectorXd b(static_cast<Eigen::Index>(g.cells()));
  for (Eigen::Index k = 0; k < b.size(); ++k) b[k] = std::sin(0.01 * static_cast<double>(k));
  const double target = 1e-9 * b.lpNorm<Eigen::Infinity>();

  GasPressureSystem sys(g, false, false, PressureMethod::kCgLaggedLdlt, 200);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
  sys.SetVoidFraction(eps_at(0.0));
  const PressureSolveStats first = sys.Solve(b, p, target);
  EXPECT_TRUE(first.refactorized);
  EXPECT_EQ(first.iterations, 1);  // the exact factor
  for (int k = 0; k < 5; ++k) {    // eps_g fixed: the factor stays exact
    p.setZero();
    const PressureSolveStats s = sys.Solve(b, p, target);
    EXPECT_FALSE(s.refactorized);
    EXPECT_EQ(s.iterations, 1);
  }

  // eps_g drifting: the charge since the last factorisation decides every refactorisation.
  struct Record {
    int iterations;
    bool refactorized;
    bool operator==(const Record&) const = default;
  };
  const auto run = [&](GasPressureSystem& s, Eigen::VectorXd& x, int from, int to,
                       std::vector<Record>& out) {
    for (int step = from; step <= to; ++step) {
      s.SetVoidFraction(eps_at(0.05 * step));
      const PressureSolveStats st = s.Solve(b, x, target);
      ASSERT_TRUE(st.solver_ok);
      ASSERT_LT(st.residual_norm, target);
      out.push_back({st.iterations, st.refactorized});
    }
  };
  const Eigen::VectorXd p_start = p;
  const PressureSystemState start = sys.State();
  std::vector<Record> whole;
  run(sys, p, 1, 60, whole);
  int charged = 0, refactorizations = 0, most = 0;
  bool cap_hit = false;
  for (std::size_t k = 0; k < whole.size(); ++k) {
    const Record& r = whole[k];
    if (r.refactorized) {
      EXPECT_TRUE(charged >= GasPressureSystem::kFactorizationCostIterations || cap_hit)
          << "solve " << k << ": refactorised with only " << charged << " stale iterations";
      EXPECT_EQ(r.iterations, 1);  // a fresh factor of this very operator
      charged = 0;
      ++refactorizations;
    } else {
      EXPECT_LT(charged, GasPressureSystem::kFactorizationCostIterations) << "solve " << k;
      EXPECT_FALSE(cap_hit) << "solve " << k;
    }
    charged += std::max(0, r.iterations - 1);
    cap_hit = r.iterations > GasPressureSystem::kLaggedRefactorIterations;
    most = std::max(most, r.iterations);
  }
  // The drift ages the factor several times over, and a stale factor still preconditions well.
  EXPECT_GE(refactorizations, 3);
  EXPECT_LE(most, GasPressureSystem::kLaggedRefactorIterations);

  // The same 60 solves with a restart after the 30th: the restored system repeats the schedule.
  GasPressureSystem first_half(g, false, false, PressureMethod::kCgLaggedLdlt, 200);
  first_half.Restore(start);
  Eigen::VectorXd x = p_start;
  std::vector<Record> split;
  run(first_half, x, 1, 30, split);
  GasPressureSystem second_half(g, false, false, PressureMethod::kCgLaggedLdlt, 200);
  second_half.Restore(first_half.State());
  run(second_half, x, 31, 60, split);
  EXPECT_TRUE(split == whole);
}

// The separable preconditioner of kCgSeparable is the exact inverse of A when eps_g varies along y
// only: every x-face of row j then carries the row's mean a_j, every y-face between rows j and
// j + 1 the interface mean b_{j+1/2}, and the outlet the top row's mean, so M = A and CG from zero
// ends in one iteration with the direct solution, for walls and for periodic x (a Fourier basis
// instead of the DCT-II one). Only the round-off of Q (eigenvectors orthonormal to ~1e-15) and of
// the Thomas elimination remains: the residual is ~1e-13 of ||b||, against the 1e-9 target. With
// walls the transforms fold into even and odd halves (gas_pressure.h); the widths cover an odd and
// an even nx, a half-row of one, and half-rows on either side of the 8-slot padding (9 -> 5 and 4
// modes, 17 -> 9 and 8, 40 -> 20 and 20): a wrong sign, slot or middle cell leaves M != A and CG
// iterating.
TEST(GasPressure, SeparablePreconditionerInvertsARowUniformVoidFractionInOneIteration) {
  for (const bool periodic_x : {false, true}) {
    for (const int nx : {1, 2, 7, 9, 17, 40}) {
      const Grid g = testing::MakeGrid(nx, 60, 0.002 * nx, 0.4, periodic_x, false);
      std::vector<double> eps(g.cells());
      for (int j = 0; j < g.ny; ++j) {
        for (int i = 0; i < g.nx; ++i)
          eps[g.cell(i, j)] = 0.55 + 0.4 * std::sin(0.2 * j) * std::sin(0.2 * j);
      }
      Eigen::VectorXd b(static_cast<Eigen::Index>(g.cells()));
      for (Eigen::Index k = 0; k < b.size(); ++k) b[k] = std::cos(0.37 * static_cast<double>(k));
      const double target = 1e-9 * b.lpNorm<Eigen::Infinity>();
      const Eigen::VectorXd p_direct = DirectPressure(g, periodic_x, eps, b);
      GasPressureSystem sep(g, periodic_x, false, PressureMethod::kCgSeparable, 50);
      ASSERT_EQ(sep.method(), PressureMethod::kCgSeparable);
      sep.SetVoidFraction(eps);
      Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
      const PressureSolveStats s = sep.Solve(b, p, target);
      EXPECT_TRUE(s.solver_ok);
      EXPECT_EQ(s.iterations, 1) << "nx " << nx << " periodic_x " << periodic_x;
      // Round-off of an exact inverse: |r| ~ 1e-16 ||A||_inf ||p||_inf, ||A||_inf <= 4 (1 / dx^2 +
      // 1 / dy^2) = 4 (2.5e5 + 2.25e4); 1e-13 leaves three decades for the sums.
      EXPECT_LT(s.residual_norm, 1e-13 * 4 * (2.5e5 + 2.25e4) * p_direct.lpNorm<Eigen::Infinity>())
          << "nx " << nx;
      EXPECT_GT(s.residual_norm, 0.0);
      EXPECT_LT((p - p_direct).lpNorm<Eigen::Infinity>(), 1e-9 * p_direct.lpNorm<Eigen::Infinity>())
          << "nx " << nx << " periodic_x " << periodic_x;
    }
  }
}

// With lateral structure (a dense annulus and a cluster in the core) M is no longer A, and CG
// iterates: its result agrees with the direct solve to the requested residual, in a handful of
// iterations (the void fraction ratio inside a row is at most 0.95 / 0.45, about 2, which bounds
// the condition number of M^-1 A by about 2 and the CG error by 2 ((sqrt 2 - 1) / (sqrt 2 + 1))^k,
// 1e-9 at k = 12); without a Dirichlet face the system falls back to the lagged LDLT.
TEST(GasPressure, SeparablePreconditionedCgSolvesLaterallyVaryingVoidFraction) {
  const Grid g = testing::MakeGrid(40, 150, 0.08, 1.0, false, false);
  std::vector<double> eps(g.cells());
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.xc(i) / g.width_m, y = g.yc(j) / g.height_m;
      const double annulus = 0.2 * std::exp(-std::min(x, 1 - x) / 0.08);
      const double cluster = 0.3 * std::exp(-(std::pow(x - 0.5, 2) + std::pow(y - 0.3, 2)) / 0.005);
      eps[g.cell(i, j)] = 0.95 - 0.1 * (1 - y) - annulus - cluster;
    }
  }
  Eigen::VectorXd b(static_cast<Eigen::Index>(g.cells()));
  for (Eigen::Index k = 0; k < b.size(); ++k) b[k] = std::sin(0.01 * static_cast<double>(k)) * 1e3;
  const double target = 1e-9 * b.lpNorm<Eigen::Infinity>();
  const Eigen::VectorXd p_direct = DirectPressure(g, false, eps, b);
  GasPressureSystem sep(g, false, false, PressureMethod::kCgSeparable, 200);
  sep.SetVoidFraction(eps);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
  const PressureSolveStats s = sep.Solve(b, p, target);
  EXPECT_LT(s.residual_norm, target);
  EXPECT_GE(s.iterations, 2);
  EXPECT_LE(s.iterations, 12);
  // The error bound of the residual bound: ||p - p*|| <= ||A^-1|| ||r||, with ||A^-1||_2 about
  // 1 / (min eps * pi^2 / (4 H^2)) ~ 1 for the outlet-and-walls operator of this 1 m riser.
  EXPECT_LT((p - p_direct).lpNorm<Eigen::Infinity>(), 10 * target);
  GasPressureSystem periodic(g, false, true, PressureMethod::kCgSeparable, 200);
  EXPECT_EQ(periodic.method(), PressureMethod::kCgLaggedLdlt);
}

}  // namespace
}  // namespace riser::solver
