// Two-way coupling, Eq. (10): the momentum the parcels gain from drag is the impulse deposited on
// the gas, in a closed periodic box with gravity off. Also bit-for-bit determinism of the driver.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "solver/fields.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"

namespace riser::solver {
namespace {

Grid BoxGrid() {
  Grid g;
  g.nx = 16;
  g.ny = 16;
  g.width_m = 0.04;
  g.height_m = 0.04;
  g.periodic_x = g.periodic_y = true;
  return g;
}

// A non-trivial divergence-free periodic gas field: u = A sin(ky y) , v = B sin(kx x), plus a
// uniform drift; pressure uniform (no buoyancy: gravity off and no pressure gradient).
GasFields SwirlingGas(const Grid& g) {
  GasFields f(g);
  const double kx = 2 * std::numbers::pi / g.width_m, ky = 2 * std::numbers::pi / g.height_m;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i <= g.nx; ++i) f.u[f.u_index(i, j)] = 0.3 + 2.0 * std::sin(ky * g.yc(j));
  }
  for (int j = 0; j <= g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) f.v[f.v_index(i, j)] = -0.2 + 1.5 * std::sin(kx * g.xc(i));
  }
  std::fill(f.p.begin(), f.p.end(), 101325.0);
  return f;
}

Parcels RandomParcels(const Grid& g, int n, unsigned seed) {
  Parcels P;
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> ux(0.0, g.width_m), uy(0.0, g.height_m), uv(-1.0, 1.0);
  for (int k = 0; k < n; ++k) P.push_back(ux(gen), uy(gen), uv(gen), uv(gen), 1e3 * uv(gen), k);
  return P;
}

ParcelPushConfig BoxConfig() {
  ParcelPushConfig c;
  c.boundary = ParcelBoundary::kPeriodic;
  c.gravity = 0.0;
  c.real_per_parcel = 100;
  c.depth_m = 0.004;
  return c;
}

TEST(ParcelCoupling, ParcelMomentumGainEqualsDepositedGasImpulse) {
  // Gravity off and uniform pressure, so drag is the only force on the parcels. After each step
  //   sum_parcels M (v1 - v0) = sum_cells S_c V_c dt   (x and y),
  // where S = drag_x, drag_y is what the gas loses (it feels -S). Both sides are sums of the same
  // per-parcel impulses J = M (v1 - v0) (a = 0), redistributed with weights summing to 1, so they
  // agree to round-off: relative 1e-12 of the total |impulse|. Checked over 20 steps, with dt from
  // 0.1 tau_p to 20 tau_p (tau_p = 63 ms) and eps_g < 1 fed back from the deposition.
  for (double dt : {6e-3, 0.2, 1.26}) {
    const Grid g = BoxGrid();
    ParcelPush push(BoxConfig(), g);
    GasFields f = SwirlingGas(g);
    Parcels P = RandomParcels(g, 20000, 5);
    push.DepositSolids(P, f);
    double worst = 0;
    for (int s = 0; s < 20; ++s) {
      double px0 = 0, py0 = 0;
      for (std::size_t k = 0; k < P.size(); ++k) {
        px0 += P.u[k];
        py0 += P.v[k];
      }
      push.Step(P, f, dt, s, s * dt);
      double px1 = 0, py1 = 0, ax = 0, ay = 0;
      for (std::size_t k = 0; k < P.size(); ++k) {
        px1 += P.u[k];
        py1 += P.v[k];
      }
      double gx = 0, gy = 0;
      for (std::size_t c = 0; c < g.cells(); ++c) {
        gx += f.drag_x[c] * push.cell_volume_m3() * dt;
        gy += f.drag_y[c] * push.cell_volume_m3() * dt;
        ax += std::abs(f.drag_x[c]) * push.cell_volume_m3() * dt;
        ay += std::abs(f.drag_y[c]) * push.cell_volume_m3() * dt;
      }
      const double m = push.parcel_mass_kg();
      const double rx = (m * (px1 - px0) - gx) / ax;
      const double ry = (m * (py1 - py0) - gy) / ay;
      worst = std::fmax(worst, std::fmax(std::abs(rx), std::abs(ry)));
    }
    std::printf("dt = %g s: worst |parcel momentum gain - gas impulse| / |impulse| = %.3g\n", dt,
                worst);
    EXPECT_LT(worst, 1e-12);
  }
}

std::vector<double> Snapshot(const Parcels& P, const GasFields& f) {
  std::vector<double> s;
  for (const auto* a : {&P.x, &P.y, &P.u, &P.v, &P.omega, &f.drag_x, &f.drag_y, &f.eps_g}) {
    s.insert(s.end(), a->begin(), a->end());
  }
  for (auto id : P.id) s.push_back(static_cast<double>(id));
  return s;
}

// 30 riser steps with inflow, walls, outflow, two-way coupling, on a sheared gas field.
std::vector<double> RiserRun(bool packet_gathers = true) {
  Grid g;
  g.nx = 40;
  g.ny = 150;
  g.width_m = 0.08;
  g.height_m = 1.0;
  ParcelPushConfig cfg;
  cfg.real_per_parcel = 100;
  cfg.inflow_parcels_per_s = 2e5;
  cfg.inlet_velocity = 1.0;
  cfg.seed = 99;
  cfg.packet_gathers = packet_gathers;
  ParcelPush push(cfg, g, 50000);
  GasFields f(g);
  for (int j = 0; j <= g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double xi = (i + 0.5) / g.nx;
      f.v[f.v_index(i, j)] = 6.0 * xi * (1 - xi) * 4.9 + 0.5 * std::sin(10.0 * j * g.dy());
    }
  }
  for (std::size_t k = 0; k < f.u.size(); ++k) f.u[k] = 0.2 * std::sin(0.01 * k);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) f.p[g.cell(i, j)] = 1e5 + 12.0 * (1.0 - g.yc(j));
  }
  Parcels P;
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> ux(0, g.width_m), uy(0, g.height_m), uv(-20, 20);
  for (int k = 0; k < 50000; ++k) P.push_back(ux(gen), uy(gen), uv(gen), uv(gen), 100 * uv(gen), k);
  for (int s = 0; s < 30; ++s) push.Step(P, f, 2e-3, s, s * 2e-3);
  return Snapshot(P, f);
}

TEST(ParcelDeterminism, SameInputsGiveSameBits) {
  const auto a = RiserRun();
  const auto b = RiserRun();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST(ParcelDeterminism, OneAndTwoThreadsGiveSameBits) {
#ifdef _OPENMP
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto one = RiserRun();
  omp_set_num_threads(2);
  const auto two = RiserRun();
  omp_set_num_threads(saved);
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(double)), 0);
#else
  GTEST_SKIP() << "built without OpenMP: the driver is serial";
#endif
}

// The packet gathers of Move (interior parcels, four axes at once) and the scalar Eq. (27) path
// must agree to the bit: the same IEEE operations in the same order, only several parcels per
// instruction. On the riser lattices (walls, extrapolated and no-slip ghost strips, inflow and
// outflow, eps_g from the deposit) and on the periodic ones, where the wrap takes the scalar path.
TEST(ParcelDeterminism, PacketGathersGiveTheBitsOfTheScalarEq27OnRiserAndPeriodicLattices) {
  const auto packets = RiserRun(true);
  const auto scalar = RiserRun(false);
  ASSERT_EQ(packets.size(), scalar.size());
  EXPECT_EQ(std::memcmp(packets.data(), scalar.data(), packets.size() * sizeof(double)), 0);

  const Grid g = BoxGrid();
  std::vector<double> box[2];
  for (int mode = 0; mode < 2; ++mode) {
    ParcelPushConfig cfg = BoxConfig();
    cfg.packet_gathers = mode == 0;
    ParcelPush push(cfg, g, 0);
    GasFields f = SwirlingGas(g);
    Parcels P = RandomParcels(g, 20000, 7);
    for (int s = 0; s < 20; ++s) push.Step(P, f, 1e-3, s, s * 1e-3);
    box[mode] = Snapshot(P, f);
  }
  ASSERT_EQ(box[0].size(), box[1].size());
  EXPECT_EQ(std::memcmp(box[0].data(), box[1].data(), box[0].size() * sizeof(double)), 0);
}

}  // namespace
}  // namespace riser::solver
