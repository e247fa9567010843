// LES closure of the gas phase: Eq. (11) with Yoshizawa's local-equilibrium subgrid energy
// (solver/sgs_yoshizawa.h), evaluated by GasSolver on prescribed velocity fields.
#include <gtest/gtest.h>

#include <cmath>

#include "gas_test_util.h"
#include "solver/gas_solver.h"
#include "solver/sgs_yoshizawa.h"

namespace riser::solver {
namespace {

CaseParams LesCase() {
  CaseParams p;
  p.scene = Scene::kGasChannel;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.les_cv = 0.05;
  p.models.les = true;
  return p;
}

using testing::MakeGrid;

// Simple shear u = G y, v = 0, periodic in x, inlet/outlet in y. On rows j <= ny - 2 every corner
// sees du/dy = G (row 0 too: the inlet ghost u_-1 = -u_0 is exactly u = G y at y = -dy/2), so
// |S| = (2 S_ij S_ij)^(1/2) = (4 (G/2)^2)^(1/2) = G and mu_t = C_v^1.5 C_eps^-0.5 rho Delta^2 G.
double ShearEddyViscosity(double dx, double dy, double shear, double* expected) {
  const int nx = 4, ny = 8;
  GasFields f(MakeGrid(nx, ny, nx * dx, ny * dy, true, false));
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i <= nx; ++i) f.u[f.u_index(i, j)] = shear * f.grid.yc(j);
  }
  CaseParams p = LesCase();
  GasSolver gas(p, f);
  gas.UpdateEddyViscosity();
  const double delta = std::sqrt(dx * dy);
  *expected = std::pow(0.05, 1.5) * 1.2 * delta * delta * shear;  // C_eps = 1
  // All interior rows must agree; return the value of cell (1, 3).
  for (int j = 0; j + 2 < ny; ++j) {
    for (int i = 0; i < nx; ++i)
      EXPECT_NEAR(f.mu_t[f.grid.cell(i, j)], *expected, 1e-12 * *expected);
  }
  return f.mu_t[f.grid.cell(1, 3)];
}

TEST(GasLes, EddyViscosityVanishesInUniformFlow) {
  // Uniform (u, v) = (0.3, 2.0) m/s in the periodic box: every velocity difference is zero, so
  // |S| = 0, k_sgs = 0 and mu_t = 0 exactly.
  GasFields f(MakeGrid(8, 8, 0.08, 0.08, true, true));
  std::fill(f.u.begin(), f.u.end(), 0.3);
  std::fill(f.v.begin(), f.v.end(), 2.0);
  CaseParams p = LesCase();
  p.scene = Scene::kPeriodicBox;
  GasSolver gas(p, f);
  gas.UpdateEddyViscosity();
  for (double m : f.mu_t) EXPECT_EQ(m, 0.0);
}

TEST(GasLes, EddyViscosityPositiveInShearAndMatchesYoshizawa) {
  // dx = 2 mm, dy = 6.67 mm (the Table 1 riser grid), G = 100 /s:
  // Delta^2 = 1.333e-5 m^2, mu_t = 0.05^1.5 * 1.2 * 1.333e-5 * 100 = 1.789e-5 Pa s.
  double expected = 0;
  const double mu_t = ShearEddyViscosity(0.002, 1.0 / 150, 100.0, &expected);
  EXPECT_GT(mu_t, 0.0);
  EXPECT_NEAR(expected, 1.789e-5, 0.001e-5);
  EXPECT_NEAR(mu_t, expected, 1e-12 * expected);
}

TEST(GasLes, EddyViscosityScalesWithFilterWidthSquaredAndStrain) {
  // mu_t = C rho Delta^2 |S|: doubling dx and dy doubles Delta and quadruples mu_t; doubling the
  // shear doubles it.
  double e = 0;
  const double base = ShearEddyViscosity(0.002, 0.004, 50.0, &e);
  EXPECT_NEAR(ShearEddyViscosity(0.004, 0.008, 50.0, &e) / base, 4.0, 1e-10);
  EXPECT_NEAR(ShearEddyViscosity(0.002, 0.004, 100.0, &e) / base, 2.0, 1e-10);
  // Anisotropic refinement: Delta^2 = dx dy, so halving dy alone halves mu_t.
  EXPECT_NEAR(ShearEddyViscosity(0.002, 0.002, 50.0, &e) / base, 0.5, 1e-10);
}

TEST(GasLes, ClosureKernelIsSmagorinskyWithYoshizawaConstants) {
  // k_sgs = (C_v / C_eps) Delta^2 |S|^2 and mu_t = C_v Delta rho k^(1/2); with C_v = 0.05 and
  // C_eps = 1 this is Smagorinsky with C_s = (0.05^1.5)^(1/2) = 0.1057.
  const double delta = 0.003, s = 40.0, rho = 1.2;
  const double k = YoshizawaSgsEnergy(delta, s, kYoshizawaCv, kYoshizawaCeps);
  EXPECT_NEAR(k, 0.05 * 9e-6 * 1600, 1e-15);  // 7.2e-4 m^2/s^2
  const double cs = 0.1057;
  EXPECT_NEAR(YoshizawaEddyViscosity(rho, delta, s, kYoshizawaCv, kYoshizawaCeps),
              rho * cs * cs * delta * delta * s, 1e-3 * rho * cs * cs * delta * delta * s);
  EXPECT_DOUBLE_EQ(LesFilterWidth(0.002, 0.008), 0.004);
}

TEST(GasLes, SwitchOffGivesZeroEddyViscosity) {
  GasFields f(MakeGrid(4, 8, 0.008, 0.032, true, false));
  for (int j = 0; j < 8; ++j) {
    for (int i = 0; i <= 4; ++i) f.u[f.u_index(i, j)] = 100.0 * f.grid.yc(j);
  }
  std::fill(f.mu_t.begin(), f.mu_t.end(), 1.0);
  CaseParams p = LesCase();
  p.models.les = false;
  GasSolver gas(p, f);
  gas.UpdateEddyViscosity();
  for (double m : f.mu_t) EXPECT_EQ(m, 0.0);
}

}  // namespace
}  // namespace riser::solver
