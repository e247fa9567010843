// The multigrid-preconditioned pressure solve (PressureMethod::kCgMultigrid,
// solver/pressure_multigrid.h): what CG needs of its preconditioner, agreement with the direct
// solve, and the property multigrid is chosen for, iteration counts that do not grow with the grid.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "solver/gas_pressure.h"
#include "solver/pressure_multigrid.h"
#include "tests/gas_test_util.h"

namespace riser::solver {
namespace {

// A riser-like void fraction: dilute top, dense bottom, a dense annulus at the walls and a cluster
// in the core (eps_g from 0.95 down to about 0.45), as a function of the position only, so that it
// is the same field on every grid.
std::vector<double> ClusteredVoidFraction(const Grid& g) {
  std::vector<double> eps(g.cells());
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.xc(i) / g.width_m, y = g.yc(j) / g.height_m;
      const double annulus = 0.2 * std::exp(-std::min(x, 1 - x) / 0.08);
      const double cluster = 0.3 * std::exp(-(std::pow(x - 0.5, 2) + std::pow(y - 0.3, 2)) / 0.005);
      eps[g.cell(i, j)] = 0.95 - 0.1 * (1 - y) - annulus - cluster;
    }
  }
  return eps;
}

// A right-hand side with structure at every scale: smooth in y plus a checkerboard-free
// pseudo-random part.
Eigen::VectorXd RightHandSide(const Grid& g) {
  Eigen::VectorXd b(static_cast<Eigen::Index>(g.cells()));
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double y = g.yc(j) / g.height_m;
      const auto k = static_cast<double>(g.cell(i, j));
      b[static_cast<Eigen::Index>(g.cell(i, j))] =
          1e3 * (std::sin(6.0 * y) + 0.3 * std::sin(12.9898 * k) * std::cos(78.233 * k));
    }
  }
  return b;
}

// CG converges only if its preconditioner B is symmetric and positive definite. The V-cycle is
// symmetric by construction (the post-smoother is the pre-smoother's adjoint, P = R^T, the coarsest
// solve exact): <B r1, r2> = <r1, B r2> up to round-off, ~1e-16 times the terms summed (about
// 1e4 cells' products), so 1e-12 relative; and <B r, r> > 0.
TEST(PressureMultigrid, VCycleIsASymmetricPositiveDefiniteOperator) {
  const Grid g = testing::MakeGrid(40, 150, 0.08, 1.0, false, false);
  GasPressureSystem sys(g, false, false, PressureMethod::kLdlt, 1);
  std::vector<double> kx, ky;
  sys.VoidFractionFaceCoefficients(ClusteredVoidFraction(g), kx, ky);
  // The finest operator in the multigrid's layout (gas_pressure.h: k_f / h^2, the outlet's
  // 2 k / dy^2 on the diagonal of the top row).
  const double idx2 = 1.0 / (g.dx() * g.dx()), idy2 = 1.0 / (g.dy() * g.dy());
  std::vector<double> fx(g.cells()), fy(g.cells()), d(g.cells(), 0.0);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.cell(i, j);
      fx[c] = i + 1 < g.nx ? kx[c] * idx2 : 0.0;
      fy[c] = j + 1 < g.ny ? ky[c] * idy2 : 0.0;
      d[c] += fx[c] + fy[c] + (j + 1 < g.ny ? 0.0 : 2.0 * ky[c] * idy2);
      if (i + 1 < g.nx) d[g.cell(i + 1, j)] += fx[c];
      if (j + 1 < g.ny) d[g.cell(i, j + 1)] += fy[c];
    }
  }
  PressureMultigrid mg;
  mg.Build(g.nx, g.ny, fx.data(), fy.data(), d.data());
  EXPECT_GE(mg.levels(), 4u);  // 40 x 150 -> 20 x 75 -> 10 x 38 -> 5 x 19 -> 3 x 10
  const std::size_t n = g.cells();
  std::vector<double> r1(n), r2(n), z1(n), z2(n);
  for (std::size_t k = 0; k < n; ++k) {
    r1[k] = std::sin(0.37 * static_cast<double>(k)) + 0.5;
    r2[k] = std::cos(1.91 * static_cast<double>(k) * static_cast<double>(k % 7));
  }
  mg.Apply(r1.data(), z1.data());
  mg.Apply(r2.data(), z2.data());
  double b12 = 0, b21 = 0, b11 = 0, b22 = 0, scale = 0;
  for (std::size_t k = 0; k < n; ++k) {
    b12 += z1[k] * r2[k];
    b21 += r1[k] * z2[k];
    b11 += z1[k] * r1[k];
    b22 += z2[k] * r2[k];
    scale += std::abs(z1[k] * r2[k]);
  }
  EXPECT_NEAR(b12, b21, 1e-12 * scale);
  EXPECT_GT(b11, 0.0);
  EXPECT_GT(b22, 0.0);
}

// On a grid of at most kCoarsestCells cells the V-cycle is the dense Cholesky solve alone, the
// exact inverse of A: CG from zero ends in one iteration at round-off, ~1e-16 ||A|| ||p|| with
// ||A||_inf <= 4 (1 / dx^2 + 1 / dy^2).
TEST(PressureMultigrid, CoarsestLevelAloneIsTheExactInverse) {
  const Grid g = testing::MakeGrid(6, 8, 0.012, 0.05, false, false);
  ASSERT_LE(g.cells(), PressureMultigrid::kCoarsestCells);
  const std::vector<double> eps = ClusteredVoidFraction(g);
  const Eigen::VectorXd b = RightHandSide(g);
  const Eigen::VectorXd p_direct = testing::DirectPressure(g, false, eps, b);
  GasPressureSystem mg(g, false, false, PressureMethod::kCgMultigrid, 50);
  mg.SetVoidFraction(eps);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
  const PressureSolveStats s = mg.Solve(b, p, 1e-9 * b.lpNorm<Eigen::Infinity>());
  EXPECT_EQ(s.iterations, 1);
  const double a_norm = 4 * (1 / (g.dx() * g.dx()) + 1 / (g.dy() * g.dy()));
  EXPECT_LT(s.residual_norm, 1e-13 * a_norm * p_direct.lpNorm<Eigen::Infinity>());
  EXPECT_LT((p - p_direct).lpNorm<Eigen::Infinity>(), 1e-12 * p_direct.lpNorm<Eigen::Infinity>());
}

// The riser grid with an annulus and a cluster: CG with the V-cycle reaches the residual target
// and agrees with the direct solve within the error the residual allows (||A^-1||_2 ~ 1 for this
// 1 m riser with an outlet: ||p - p*|| <= 10 target, as for the separable preconditioner). With
// one zebra sweep before and after the coarse correction each CG iteration reduces the residual
// by a factor of about 0.15, so 1e-9 of ||b|| takes about 11 iterations: at most 12 are allowed.
TEST(PressureMultigrid, CgWithVCycleMatchesDirectSolveOnClusteredVoidFraction) {
  const Grid g = testing::MakeGrid(40, 150, 0.08, 1.0, false, false);
  const std::vector<double> eps = ClusteredVoidFraction(g);
  const Eigen::VectorXd b = RightHandSide(g);
  const double target = 1e-9 * b.lpNorm<Eigen::Infinity>();
  const Eigen::VectorXd p_direct = testing::DirectPressure(g, false, eps, b);
  GasPressureSystem mg(g, false, false, PressureMethod::kCgMultigrid, 200);
  ASSERT_EQ(mg.method(), PressureMethod::kCgMultigrid);
  mg.SetVoidFraction(eps);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
  const PressureSolveStats s = mg.Solve(b, p, target);
  EXPECT_TRUE(s.solver_ok);
  EXPECT_LT(s.residual_norm, target);
  EXPECT_LE(s.iterations, 12);
  EXPECT_LT((p - p_direct).lpNorm<Eigen::Infinity>(), 10 * target);
}

// Multigrid's point: its error reduction per cycle does not depend on the cell size, so the
// iterations to the same relative residual stay about flat as the grid is refined (2x in each
// direction, 16x the cells from 40 x 150 to 160 x 600), where those of a one-level preconditioner
// grow with the square root of the condition number, 2x per refinement (4x from 40 to 160
// columns: Jacobi-preconditioned CG needs hundreds here). Measured: 11, 12 and 13; allowed: two
// more per refinement, at most three more on the finest grid than on the coarsest.
TEST(PressureMultigrid, IterationsDoNotGrowWithGridRefinement) {
  std::vector<int> iterations;
  for (const int nx : {40, 80, 160}) {
    const Grid g = testing::MakeGrid(nx, nx * 15 / 4, 0.08, 1.0, false, false);
    const std::vector<double> eps = ClusteredVoidFraction(g);
    const Eigen::VectorXd b = RightHandSide(g);
    GasPressureSystem mg(g, false, false, PressureMethod::kCgMultigrid, 200);
    mg.SetVoidFraction(eps);
    Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
    const PressureSolveStats s = mg.Solve(b, p, 1e-9 * b.lpNorm<Eigen::Infinity>());
    EXPECT_LT(s.relative_residual, 1e-8) << "nx " << nx;
    iterations.push_back(s.iterations);
  }
  EXPECT_LE(iterations[2], iterations[0] + 3)
      << iterations[0] << " " << iterations[1] << " " << iterations[2];
  EXPECT_LE(iterations[1], iterations[0] + 2);
  EXPECT_LE(iterations[2], iterations[1] + 2);
}

// Periodic boundaries have no line-smoother and aggregation here: periodic in y (no Dirichlet face)
// the system is solved by the lagged LDLT, periodic in x (with the outlet) by the separable
// preconditioner, which has a Fourier basis for it.
TEST(PressureMultigrid, PeriodicBoundariesFallBackToMethodsThatSupportThem) {
  const Grid g = testing::MakeGrid(8, 16, 0.016, 0.1, false, false);
  EXPECT_EQ(GasPressureSystem(g, false, true, PressureMethod::kCgMultigrid, 10).method(),
            PressureMethod::kCgLaggedLdlt);
  EXPECT_EQ(GasPressureSystem(g, true, false, PressureMethod::kCgMultigrid, 10).method(),
            PressureMethod::kCgSeparable);
  EXPECT_EQ(GasPressureSystem(g, false, false, PressureMethod::kCgMultigrid, 10).method(),
            PressureMethod::kCgMultigrid);
}

}  // namespace
}  // namespace riser::solver
