// Grid mapping (Eq. 27) and deposition (reverse Eq. 27, Eq. 10, Eq. 28-29).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "solver/fields.h"
#include "solver/interpolation.h"
#include "solver/parcel_boundary.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"
#include "solver/porosity.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {
namespace {

Grid RiserGrid() {
  Grid g;
  g.nx = 8;
  g.ny = 12;
  g.width_m = 0.08;
  g.height_m = 0.3;
  return g;
}

ParcelPushConfig Config(ParcelBoundary b) {
  ParcelPushConfig c;
  c.boundary = b;
  c.real_per_parcel = 100;
  c.depth_m = 0.01;
  return c;
}

// Linear fields: u = 1 + 2 x - 3 y, v = -0.5 + 4 x + 5 y, p = 1e5 + 30 x - 7 y.
double Lu(double x, double y) { return 1.0 + 2.0 * x - 3.0 * y; }
double Lv(double x, double y) { return -0.5 + 4.0 * x + 5.0 * y; }
double Lp(double x, double y) { return 1e5 + 30.0 * x - 7.0 * y; }

GasFields LinearFields(const Grid& g) {
  GasFields f(g);
  const double dx = g.dx(), dy = g.dy();
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i <= g.nx; ++i) f.u[f.u_index(i, j)] = Lu(i * dx, (j + 0.5) * dy);
  }
  for (int j = 0; j <= g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) f.v[f.v_index(i, j)] = Lv((i + 0.5) * dx, j * dy);
  }
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) f.p[g.cell(i, j)] = Lp(g.xc(i), g.yc(j));
  }
  return f;
}

TEST(ParcelInterpolation, Eq27IsExactForLinearFieldsUpToTheBoundaries) {
  // Bilinear weights reproduce any a + b x + c y exactly; in the half-cell strips beyond the
  // outermost nodes the kExtrapolate rule extends the same linear function. The pressure gradient
  // from central differences of a linear p is exact on every face (boundary faces copy theirs).
  const Grid g = RiserGrid();
  ParcelPushConfig cfg = Config(ParcelBoundary::kRiser);
  cfg.wall_tangential_rule = EdgeRule::kExtrapolate;
  ParcelPush push(cfg, g);
  const GasFields f = LinearFields(g);
  push.ComputePressureGradient(f);
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> ux(0.0, g.width_m), uy(0.0, g.height_m);
  double worst = 0;
  for (int k = 0; k < 20000; ++k) {
    // Every fourth point on an edge or a corner, to cover the strips exactly.
    double x = ux(gen), y = uy(gen);
    if (k % 4 == 1) x = (k % 8 == 1) ? 0.0 : g.width_m;
    if (k % 4 == 2) y = (k % 8 == 2) ? 0.0 : g.height_m;
    const double ug = Gather(StencilAt(x, y, push.x_face_lattice()), f.u.data());
    const double vg = Gather(StencilAt(x, y, push.y_face_lattice()), f.v.data());
    const double gx = Gather(StencilAt(x, y, push.x_face_lattice()), push.dpdx_faces().data());
    const double gy =
        Gather(StencilAt(x, y, push.y_face_gradient_lattice()), push.dpdy_faces().data());
    worst = std::fmax(worst, std::abs(ug - Lu(x, y)));
    worst = std::fmax(worst, std::abs(vg - Lv(x, y)));
    worst = std::fmax(worst, std::abs(gx - 30.0) / 30.0);
    worst = std::fmax(worst, std::abs(gy + 7.0) / 7.0);
  }
  EXPECT_LT(worst, 1e-9);  // p ~ 1e5 Pa differenced over 1e-2 m: round-off ~1e5 * 1e-16 / 1e-2
}

TEST(ParcelInterpolation, Eq27WeightsMatchThePaperAreas) {
  // Eq. (27) for a parcel at offsets (l_x, l_y) from node (i, j): weights (dx - l_x)(dy - l_y),
  // l_x (dy - l_y), (dx - l_x) l_y and l_x l_y over dx dy.
  const LatticeAxis ax{0.01, 0.5, 8, EdgeRule::kFold};
  const LatticeAxis ay{0.02, 0.5, 12, EdgeRule::kFold};
  const Lattice lat{ax, ay, 8};
  const double lx = 0.003, ly = 0.015;
  const double x = 2.5 * 0.01 + lx, y = 4.5 * 0.02 + ly;  // from centre (2, 4)
  const Stencil s = StencilAt(x, y, lat);
  const double a = 0.01 * 0.02;
  EXPECT_EQ(s.idx[0], 4u * 8 + 2);
  EXPECT_EQ(s.idx[3], 5u * 8 + 3);
  EXPECT_NEAR(s.w[0], (0.01 - lx) * (0.02 - ly) / a, 1e-12);
  EXPECT_NEAR(s.w[1], lx * (0.02 - ly) / a, 1e-12);
  EXPECT_NEAR(s.w[2], (0.01 - lx) * ly / a, 1e-12);
  EXPECT_NEAR(s.w[3], lx * ly / a, 1e-12);
}

TEST(ParcelInterpolation, NoSlipGhostGivesZeroTangentialGasVelocityAtTheWalls) {
  // With the MAC ghost v_ghost = -v_first the gathered v vanishes on x = 0 and x = W and equals the
  // node value half a cell inside.
  const Grid g = RiserGrid();
  ParcelPush push(Config(ParcelBoundary::kRiser), g);
  const GasFields f = LinearFields(g);
  const Lattice& L = push.y_face_lattice();
  for (double y : {0.0, 0.07, 0.3}) {
    EXPECT_NEAR(Gather(StencilAt(0.0, y, L), f.v.data()), 0.0, 1e-14);
    EXPECT_NEAR(Gather(StencilAt(g.width_m, y, L), f.v.data()), 0.0, 1e-14);
    EXPECT_NEAR(Gather(StencilAt(0.5 * g.dx(), y, L), f.v.data()), Lv(0.5 * g.dx(), y), 1e-12);
  }
}

TEST(ParcelInterpolation, PeriodicStencilWraps) {
  // On the periodic lattice a point and its images one period away gather the same value.
  Grid g = RiserGrid();
  g.periodic_x = g.periodic_y = true;
  ParcelPush push(Config(ParcelBoundary::kPeriodic), g);
  GasFields f(g);
  for (std::size_t k = 0; k < f.u.size(); ++k) f.u[k] = std::sin(0.37 * k);
  const Lattice& L = push.x_face_lattice();
  for (double x : {0.0, 0.001, 0.0795}) {
    for (double y : {0.0, 0.01, 0.299}) {
      const double a = Gather(StencilAt(x, y, L), f.u.data());
      EXPECT_NEAR(Gather(StencilAt(x + g.width_m, y - g.height_m, L), f.u.data()), a, 1e-12);
      const Stencil s = StencilAt(x, y, L);
      EXPECT_NEAR(s.w[0] + s.w[1] + s.w[2] + s.w[3], 1.0, 1e-15);
    }
  }
}

TEST(ParcelPeriodic, WrapMapsIntoThePeriod) {
  EXPECT_EQ(WrapPeriodic(0.03, 0.04), 0.03);
  EXPECT_NEAR(WrapPeriodic(0.05, 0.04), 0.01, 1e-17);
  EXPECT_NEAR(WrapPeriodic(-0.01, 0.04), 0.03, 1e-17);
  EXPECT_NEAR(WrapPeriodic(-12.345, 0.04), 0.04 * (-12.345 / 0.04 - std::floor(-12.345 / 0.04)),
              1e-12);
  const double tiny = WrapPeriodic(-1e-18, 0.04);  // rounds onto the period: mapped to 0
  EXPECT_GE(tiny, 0.0);
  EXPECT_LT(tiny, 0.04);
  EXPECT_TRUE(std::isnan(WrapPeriodic(NAN, 0.04)));
}

TEST(ParcelDeposition, ConservesTheDepositedTotalsExactly) {
  // Reverse Eq. (27) on the cell centres, boundary weights folded into the edge cells: the weights
  // of every parcel sum to 1, so sum_c drag_c V dt equals the total drag impulse on the particles,
  // and sum_c eps_s,c dx dy depth equals the total particle volume (slab), to round-off.
  const Grid g = RiserGrid();
  ParcelPushConfig cfg = Config(ParcelBoundary::kRiser);
  cfg.real_per_parcel = 10;
  ParcelPush push(cfg, g);
  GasFields f = LinearFields(g);
  std::fill(f.p.begin(), f.p.end(), 1e5);
  Parcels P;
  std::mt19937_64 gen(3);
  std::uniform_real_distribution<double> ux(0.0, g.width_m), uy(0.0, g.height_m), uv(-3, 3);
  for (int k = 0; k < 5000; ++k) {
    double x = ux(gen), y = uy(gen);
    if (k % 10 == 0) x = 0.0;  // on the wall: all weight in the edge cells
    if (k % 10 == 1) y = g.height_m;
    P.push_back(x, y, uv(gen), uv(gen), 0.0, k);
  }
  const double dt = 1e-3;
  push.Move(P, f, dt, 0, 0.0);
  push.DepositDrag(f, dt);
  double sx = 0, sy = 0;
  for (std::size_t c = 0; c < g.cells(); ++c) {
    sx += f.drag_x[c] * push.cell_volume_m3() * dt;
    sy += f.drag_y[c] * push.cell_volume_m3() * dt;
  }
  EXPECT_NEAR(sx / push.last_drag_impulse_x(), 1.0, 1e-12);
  EXPECT_NEAR(sy / push.last_drag_impulse_y(), 1.0, 1e-12);

  push.DepositSolids(P, f);
  double solids_volume = 0;
  for (std::size_t c = 0; c < g.cells(); ++c) {
    solids_volume += (1.0 - f.eps_g[c]) * g.dx() * g.dy() * cfg.depth_m;
  }
  const double expected =
      static_cast<double>(P.size()) * cfg.real_per_parcel * std::numbers::pi / 6.0 * 1e-12;
  EXPECT_EQ(push.counters().eps_bound_hits_last, 0u);
  EXPECT_NEAR(solids_volume / expected, 1.0, 1e-9);  // 1 - eps_g ~ 1e-4: cancellation ~1e-12
}

TEST(ParcelDeposition, ChunkedDepositsAreTheSameBitsOnOneAndTwoThreadsAndConserveTotals) {
  // 40 000 parcels = 5 deposit chunks of 8192 (the last partial). Most are in row order, as the
  // DSMC sort leaves them; every 7th is placed anywhere, so chunk bands overlap and some span the
  // whole grid. The deposits must give the same bits on 1 and 2 threads (the chunking is fixed,
  // the bands are merged in chunk order) and still conserve the impulse and the particle volume.
  const Grid g = RiserGrid();
  ParcelPushConfig cfg = Config(ParcelBoundary::kRiser);
  cfg.real_per_parcel = 0.01;  // 400 real particles in all: eps_s stays far below packing
  const int n = 40000;
  ASSERT_GT(static_cast<std::size_t>(n), 4 * ParcelPush::kDepositChunk);
  Parcels P0;
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0), uv(-3, 3);
  std::vector<double> ys(n);
  for (double& y : ys) y = g.height_m * u01(gen);
  std::sort(ys.begin(), ys.end());
  for (int k = 0; k < n; ++k) {
    const double y = k % 7 == 0 ? g.height_m * u01(gen) : ys[k];
    P0.push_back(g.width_m * u01(gen), y, uv(gen), uv(gen), 0.0, k);
  }
  const double dt = 1e-3;
  std::vector<double> dx[2], dy[2], dk[2], eg[2];
  for (int t = 0; t < 2; ++t) {
#ifdef _OPENMP
    omp_set_num_threads(t + 1);
#endif
    ParcelPush push(cfg, g);
    GasFields f = LinearFields(g);
    std::fill(f.p.begin(), f.p.end(), 1e5);
    Parcels P = P0;
    push.Move(P, f, dt, 0, 0.0);
    push.DepositDrag(f, dt);
    push.DepositSolids(P, f);
    dx[t] = f.drag_x;
    dy[t] = f.drag_y;
    dk[t] = f.drag_coeff;
    eg[t] = f.eps_g;
    if (t == 0) {
      double sx = 0, vol = 0;
      for (std::size_t c = 0; c < g.cells(); ++c) {
        sx += f.drag_x[c] * push.cell_volume_m3() * dt;
        vol += (1.0 - f.eps_g[c]) * g.dx() * g.dy() * cfg.depth_m;
      }
      EXPECT_NEAR(sx / push.last_drag_impulse_x(), 1.0, 1e-12);
      // n 0.01 (pi/6) d^3 = 2.09e-10 m^3; 1 - eps_g ~ 1e-8 per cell: cancellation ~1e-8 relative.
      EXPECT_NEAR(vol / (n * cfg.real_per_parcel * std::numbers::pi / 6.0 * 1e-12), 1.0, 1e-6);
    }
  }
#ifdef _OPENMP
  omp_set_num_threads(2);
#endif
  const auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
  };
  EXPECT_TRUE(same(dx[0], dx[1]));
  EXPECT_TRUE(same(dy[0], dy[1]));
  EXPECT_TRUE(same(dk[0], dk[1]));
  EXPECT_TRUE(same(eg[0], eg[1]));
}

TEST(ParcelDeposition, VoidFractionIsBoundedNearPackingAndCounted) {
  // 6e4 parcels x 100 particles of 0.1 mm (5.236e-13 m^3 each) at one cell centre put 3.14e-6 m^3
  // into one 1 cm x 2.5 cm x 1 cm slab cell (2.5e-6 m^3): eps_s = 1.26 > eps_s_max = 0.63, so eps_g
  // is raised to the bound 1 - eps_s_max = 0.37 and the event is counted once; neighbours
  // untouched.
  const Grid g = RiserGrid();
  ParcelPush push(Config(ParcelBoundary::kRiser), g);
  GasFields f(g);
  Parcels P;
  for (int k = 0; k < 60000; ++k) P.push_back(g.xc(3), g.yc(5), 0, 0, 0, k);
  push.DepositSolids(P, f);
  EXPECT_DOUBLE_EQ(f.eps_g[g.cell(3, 5)], 1.0 - 0.63);
  EXPECT_EQ(push.counters().eps_bound_hits_last, 1u);
  EXPECT_DOUBLE_EQ(f.eps_g[g.cell(2, 5)], 1.0);
  // The monolayer reading, Eq. (28)-(29): one parcel of 100 disks of 0.1 mm in a 1 cm x 2.5 cm cell
  // covers a = 100 pi/4 1e-8 / 2.5e-4 = 3.1416e-3 of it; eps_s = 0.85738 a^1.5.
  ParcelPushConfig mono = Config(ParcelBoundary::kRiser);
  mono.depth_model = DepthModel::kMonolayer;
  ParcelPush pm(mono, g);
  Parcels one;
  one.push_back(g.xc(1), g.yc(1), 0, 0, 0, 0);
  pm.DepositSolids(one, f);
  const double a = 100 * std::numbers::pi / 4 * 1e-8 / (g.dx() * g.dy());
  EXPECT_NEAR(1.0 - f.eps_g[g.cell(1, 1)], kMonolayerTo3D * std::pow(a, 1.5), 1e-15);
  EXPECT_NEAR(pm.cell_volume_m3(), g.dx() * g.dy() * 1e-4, 1e-20);
}

}  // namespace
}  // namespace riser::solver
