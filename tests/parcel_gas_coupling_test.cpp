// Two-way coupling with the real gas solver (solver/gas_solver.h): gas plus parcel momentum in a
// closed periodic box with gravity off.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "solver/case_params.h"
#include "solver/errors.h"
#include "solver/fields.h"
#include "solver/gas_solver.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"

namespace riser::solver {
namespace {

// Total x and y momentum [kg m/s] of the gas on the MAC faces (eps_g = 1 here: rho_g u dx dy D per
// face, periodic faces counted once) and of the parcels (M v).
void Momentum(const GasFields& f, const Parcels& P, double rho_g, double depth, double m_parcel,
              double& gas_x, double& gas_y, double& par_x, double& par_y) {
  const Grid& g = f.grid;
  const double vol = g.dx() * g.dy() * depth;
  gas_x = gas_y = par_x = par_y = 0;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      gas_x += rho_g * f.u[f.u_index(i, j)] * vol;
      gas_y += rho_g * f.v[f.v_index(i, j)] * vol;
    }
  }
  for (std::size_t k = 0; k < P.size(); ++k) {
    par_x += m_parcel * P.u[k];
    par_y += m_parcel * P.v[k];
  }
}

// The closed periodic box of the tests below: 40 mm x 40 mm x 4 mm, 16 x 16 cells, air, gravity
// off, Table 1 particles, real_per_parcel particles per parcel, fixed dt = 2e-4 s.
CaseParams BoxCase(double real_per_parcel) {
  CaseParams c;
  c.scene = Scene::kPeriodicBox;
  c.width_m = c.height_m = 0.04;
  c.nx = c.ny = 16;
  c.depth_m = 0.004;
  c.rho_g = 1.2;
  c.mu_g = 1.5e-5;
  c.gravity = 0.0;
  c.d_p = 1e-4;
  c.rho_s = 1700;
  c.real_per_parcel = real_per_parcel;
  c.models.les = false;
  c.models.two_way_coupling = true;
  c.adaptive_dt = false;
  c.fixed_dt_s = 2e-4;
  return c;
}

Grid PeriodicGrid(const CaseParams& c) {
  Grid g;
  g.nx = c.nx;
  g.ny = c.ny;
  g.width_m = c.width_m;
  g.height_m = c.height_m;
  g.periodic_x = g.periodic_y = true;
  return g;
}

// eps_g held at 1 (no solids deposition) and no parcel buoyancy: drag is the only exchange.
ParcelPushConfig BoxPushConfig(const CaseParams& c) {
  ParcelPushConfig cfg = ParcelPushConfig::FromCase(c);
  cfg.deposit_solids = false;
  cfg.buoyancy = false;
  return cfg;
}

// 20000 parcels placed uniformly, thrown with (0.8, -0.5) m/s plus uniform noise of +-0.3 m/s.
Parcels ThrownParcels(const CaseParams& c) {
  Parcels P;
  std::mt19937_64 gen(9);
  std::uniform_real_distribution<double> ux(0, c.width_m), uy(0, c.height_m), un(-0.3, 0.3);
  for (int k = 0; k < 20000; ++k)
    P.push_back(ux(gen), uy(gen), 0.8 + un(gen), -0.5 + un(gen), 0, k);
  return P;
}

TEST(ParcelGasCoupling, GasPlusParcelMomentumConservedInPeriodicBox) {
  // Gas at rest, 20000 parcels (100 particles each) thrown with a mean velocity (0.8, -0.5) m/s
  // plus noise, gravity off, eps_g held at 1 (solids deposition off, so the projection is plain
  // div u = 0 and the pressure force on the gas, -grad p, sums to zero over the periodic faces) and
  // parcel buoyancy off (with eps_g = 1 the gas already takes all of -grad p). Drag is then the
  // only exchange: what the parcels lose, the gas gains through -S averaged to the faces (the
  // face average 0.5 (S_i-1 + S_i) sums to sum_c S_c on a periodic grid). The solids loading is
  // 230 (1.8e-3 kg of particles in 7.7e-6 kg of gas), so within 0.04 s the gas is dragged almost
  // to the parcels' mean velocity. The gas solver's advective form of convection is not exactly
  // conservative in general, but with a nearly uniform gas velocity its defect stays at round-off:
  // measured drift ~1e-14 of the initial momentum; required < 1e-12.
  const CaseParams c = BoxCase(100);
  const Grid g = PeriodicGrid(c);
  GasFields f(g);
  // The exact exchange holds for the explicit gas-side drag; the point-implicit default trades it
  // for stability in dense cells (GasSolverOptions::implicit_drag; tested below).
  GasSolverOptions explicit_drag;
  explicit_drag.implicit_drag = false;
  GasSolver gas(c, f, explicit_drag);
  ParcelPush push(BoxPushConfig(c), g);
  Parcels P = ThrownParcels(c);

  double gx, gy, px, py;
  Momentum(f, P, c.rho_g, c.depth_m, push.parcel_mass_kg(), gx, gy, px, py);
  const double tx0 = gx + px, ty0 = gy + py, scale = std::hypot(px, py);
  const double dt = c.fixed_dt_s;
  double worst = 0;
  for (int s = 0; s < 200; ++s) {
    gas.Step(dt, s, s * dt);         // uses the drag deposited by the previous parcel step
    push.Step(P, f, dt, s, s * dt);  // moves the parcels, deposits this step's drag
    // The gas receives this step's drag only in its next step: count that impulse as in transit.
    Momentum(f, P, c.rho_g, c.depth_m, push.parcel_mass_kg(), gx, gy, px, py);
    const double in_transit_x = push.last_drag_impulse_x();
    const double in_transit_y = push.last_drag_impulse_y();
    const double ex = (gx + px - in_transit_x) - tx0;
    const double ey = (gy + py - in_transit_y) - ty0;
    worst = std::fmax(worst, std::hypot(ex, ey) / scale);
  }
  std::printf(
      "gas+parcels: parcel momentum %.6g -> %.6g kg m/s (x), gas 0 -> %.6g (mean u %.4f "
      "m/s); worst drift of the total %.3g of the initial momentum\n",
      tx0, px, gx, gx / (c.rho_g * c.width_m * c.height_m * c.depth_m), worst);
  // The exchange is substantial: the mean gas velocity has risen from 0 towards the parcels' 0.8.
  const double gas_mass = c.rho_g * c.width_m * c.height_m * c.depth_m;
  EXPECT_GT(gx / gas_mass, 0.5);
  EXPECT_LT(gy / gas_mass, -0.3);
  EXPECT_LT(worst, 1e-12);
}

// The box above at ten times the solids loading (1000 particles per parcel): beta dt / (rho_g
// eps_g) = loading x dt / tau_p = 2300 x 2e-4 / 0.063 = 7.3 > 2, beyond the explicit update's
// stability limit (its amplification factor is |1 - 7.3| = 6.3 per step). Returns the largest gas
// speed reached, or infinity when the run diverged (DivergenceError).
double DenseBoxPeakGasSpeed(bool implicit_drag) {
  const CaseParams c = BoxCase(1000);
  const Grid g = PeriodicGrid(c);
  GasFields f(g);
  GasSolverOptions opt;
  opt.implicit_drag = implicit_drag;
  GasSolver gas(c, f, opt);
  ParcelPush push(BoxPushConfig(c), g);
  Parcels P = ThrownParcels(c);
  double peak = 0;
  try {
    for (int s = 0; s < 200; ++s) {
      gas.Step(c.fixed_dt_s, s, s * c.fixed_dt_s);
      push.Step(P, f, c.fixed_dt_s, s, s * c.fixed_dt_s);
      for (double u : f.u) peak = std::fmax(peak, std::fabs(u));
      for (double v : f.v) peak = std::fmax(peak, std::fabs(v));
    }
  } catch (const DivergenceError&) {
    return INFINITY;
  }
  return peak;
}

TEST(ParcelGasCoupling, ImplicitGasDragStaysBoundedWhereExplicitDiverges) {
  // The parcels start at |v| <= 1.1 m/s and only lose speed to the gas, so a bounded gas can never
  // exceed that; the explicit update overshoots by a factor 6.3 per step and runs away.
  const double implicit_peak = DenseBoxPeakGasSpeed(true);
  const double explicit_peak = DenseBoxPeakGasSpeed(false);
  std::printf("peak gas speed: implicit drag %.4g m/s, explicit drag %.4g m/s\n", implicit_peak,
              explicit_peak);
  EXPECT_LT(implicit_peak, 1.2);
  EXPECT_GT(explicit_peak, 10.0);
}

}  // namespace
}  // namespace riser::solver
