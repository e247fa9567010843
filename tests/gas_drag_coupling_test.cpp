// Interphase drag coupling of the gas solver (solver/gas_solver.h, UpdateDragDamping): steady gas
// flow through a frozen porous block. The block stands for parcels held at rest (v_p = 0): every
// step deposits S = beta u_c in its cells (u_c the gas velocity at the cell centre, beta a fixed
// coefficient), as a frozen parcel at each cell centre with a linear drag law would. The parcel
// integrator is left out on purpose: a parcel restarted from rest each step deposits the mean of
// its drag over the step, m u (1 - e^{-dt/tau}) / dt, which depends on dt through the parcel's own
// scheme, not through the coupling tested here.
//
// The channel: 20 mm x 80 mm, 10 x 40 cells (2 mm), no-slip walls, inlet U = 0.1 m/s at the
// bottom, pressure outlet at the top, gravity on, LES off. The gas viscosity is 100 x that of air
// (1.5e-3 Pa s): the slowest viscous mode decays as exp(-pi^2 nu t / W^2) = exp(-31 t/s), so the
// flow is steady to 1e-8 after 0.6 s, and Re = U W / nu = 1.6 keeps the donor-cell diffusion,
// which grows with dt (u^2 dt / 2 <= 0.2^2 x 4e-4 / 2 = 8e-6 m^2/s against nu = 1.25e-3 m^2/s,
// 0.6%), out of a flow whose momentum flux is itself ~0.6% of the pressure force (below).
//
// The block: columns 3..6 and rows 17..22 (8 x 12 mm in the middle of the channel), eps_g = 0.8,
// beta = 1e4 kg/(m^3 s), of the order of Di Felice's coefficient for Table 1 particles at
// eps_s = 0.2 (eps_s rho_s / tau_Stokes x eps_g^{1 - chi} = 0.2 x 1700 / 0.063 x 0.8^{-2.7}
// = 9.9e3). The point-implicit factor of its faces, dt beta / (eps_g rho_g), runs from 0.10 at
// dt = 1e-5 s to 4.2 at 4e-4 s; explicit coupling is stable only below dt = 2 eps_g rho_g / beta =
// 1.9e-4 s.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>
#include <vector>

#include "solver/case_params.h"
#include "solver/fields.h"
#include "solver/gas_solver.h"
#include "tests/gas_test_util.h"

namespace riser::solver {
namespace {

constexpr int kNx = 10, kNy = 40;
constexpr double kWidth = 0.02, kHeight = 0.08;
constexpr double kDx = kWidth / kNx, kDy = kHeight / kNy;
constexpr double kMu = 1.5e-3, kRho = 1.2, kU = 0.1, kGravity = 9.81;
constexpr double kBeta = 1e4, kBlockEps = 0.8;
constexpr int kBlockI0 = 3, kBlockI1 = 6, kBlockJ0 = 17, kBlockJ1 = 22;
// Control volume of the momentum balance: the v-faces from just above row kCvBottom's centre to
// row kCvTop's centre, 6 to 7 cells clear of the block.
constexpr int kCvBottom = 10, kCvTop = 30;
constexpr double kEndTime = 0.6;

bool InBlock(int i, int j) {
  return i >= kBlockI0 && i <= kBlockI1 && j >= kBlockJ0 && j <= kBlockJ1;
}

CaseParams ChannelCase(double dt) {
  CaseParams c;
  c.scene = Scene::kRiser;
  c.width_m = kWidth;
  c.height_m = kHeight;
  c.nx = kNx;
  c.ny = kNy;
  c.rho_g = kRho;
  c.mu_g = kMu;
  c.superficial_velocity = kU;
  c.outlet_pressure_pa = 0;
  c.gravity = kGravity;
  c.models.les = false;
  c.models.two_way_coupling = true;
  c.adaptive_dt = false;
  c.fixed_dt_s = dt;
  return c;
}

struct BlockFlow {
  double flow_split = 0;      // share of the gas flux through the block at its mid-height face [-]
  double pressure_drop = 0;   // lateral-mean p, 3 rows below the block minus 3 rows above [Pa]
  double drag = 0;            // sum of S_y dx dy over the block: y-drag on the block [N/m]
  double pressure_force = 0;  // sum over the CV's v-faces of eps_f (p_{j-1} - p_j) dx [N/m]
  double wall_shear = 0;      // friction of both walls on the CV's gas, along -y [N/m]
  double gas_weight = 0;      // sum over the CV's v-faces of eps_f rho g dx dy [N/m]
  double momentum_flux = 0;   // rho sum eps v^2 dx, top end minus bottom end of the CV [N/m]
  double normal_viscous = 0;  // sum tau_yy dx, top end minus bottom end [N/m]
  double steadiness = 0;      // max |v^{n+1} - v^n| / (dt U) of the last step [1/s / (1/s)]
};

double CellV(const GasFields& f, int i, int j) {
  return 0.5 * (f.v[f.v_index(i, j)] + f.v[f.v_index(i, j + 1)]);
}
double CellU(const GasFields& f, int i, int j) {
  return 0.5 * (f.u[f.u_index(i, j)] + f.u[f.u_index(i + 1, j)]);
}

// The drag the frozen block deposits for the gas as it is now.
void DepositFrozenBlock(GasFields& f) {
  for (int j = 0; j < kNy; ++j) {
    for (int i = 0; i < kNx; ++i) {
      const std::size_t c = f.grid.cell(i, j);
      const double beta = InBlock(i, j) ? kBeta : 0.0;
      f.drag_x[c] = beta * CellU(f, i, j);
      f.drag_y[c] = beta * CellV(f, i, j);
      f.drag_coeff[c] = beta;
    }
  }
}

// How the gas takes the drag: explicitly, or point-implicitly with either projection
// (GasSolverOptions::incremental_pressure).
enum class Coupling { kExplicit, kPartialElimination, kIncremental };

const char* Name(Coupling c) {
  switch (c) {
    case Coupling::kExplicit:
      return "explicit";
    case Coupling::kPartialElimination:
      return "partial elimination";
    case Coupling::kIncremental:
      return "incremental";
  }
  return "?";
}

BlockFlow RunBlock(double dt, Coupling coupling) {
  const CaseParams c = ChannelCase(dt);
  GasFields f(testing::MakeGrid(kNx, kNy, kWidth, kHeight, false, false));
  for (int j = 0; j < kNy; ++j) {
    for (int i = 0; i < kNx; ++i) f.eps_g[f.grid.cell(i, j)] = InBlock(i, j) ? kBlockEps : 1.0;
  }
  GasSolverOptions opt;
  opt.implicit_drag = coupling != Coupling::kExplicit;
  opt.incremental_pressure = coupling == Coupling::kIncremental;
  GasSolver gas(c, f, opt);
  gas.InitializeUniformFlow();
  const auto steps = static_cast<std::uint64_t>(std::llround(kEndTime / dt));
  std::vector<double> v_before;
  for (std::uint64_t n = 0; n < steps; ++n) {
    DepositFrozenBlock(f);
    if (n + 1 == steps) v_before = f.v;
    gas.Step(dt, n, static_cast<double>(n) * dt);
  }
  DepositFrozenBlock(f);  // S of the final state

  BlockFlow r;
  for (std::size_t k = 0; k < f.v.size(); ++k) {
    r.steadiness = std::max(r.steadiness, std::abs(f.v[k] - v_before[k]) / (dt * kU));
  }
  const auto eps = [&](int i, int j) { return f.eps_g[f.grid.cell(i, j)]; };
  const auto p = [&](int i, int j) { return f.p[f.grid.cell(i, j)]; };
  // Flow split at the v-face between the block's rows 19 and 20.
  const int jm = (kBlockJ0 + kBlockJ1 + 1) / 2;
  double through = 0, total = 0;
  for (int i = 0; i < kNx; ++i) {
    const double q = 0.5 * (eps(i, jm - 1) + eps(i, jm)) * f.v[f.v_index(i, jm)] * kDx;
    total += q;
    if (i >= kBlockI0 && i <= kBlockI1) through += q;
  }
  r.flow_split = through / total;
  double p_below = 0, p_above = 0;
  for (int i = 0; i < kNx; ++i) {
    p_below += p(i, kBlockJ0 - 3) / kNx;
    p_above += p(i, kBlockJ1 + 3) / kNx;
  }
  r.pressure_drop = p_below - p_above;
  for (int j = kBlockJ0; j <= kBlockJ1; ++j) {
    for (int i = kBlockI0; i <= kBlockI1; ++i) r.drag += f.drag_y[f.grid.cell(i, j)] * kDx * kDy;
  }
  // The CV: v-faces j = kCvBottom + 1 .. kCvTop, each a dx x dy control volume centred on it.
  for (int j = kCvBottom + 1; j <= kCvTop; ++j) {
    for (int i = 0; i < kNx; ++i) {
      const double eps_f = 0.5 * (eps(i, j - 1) + eps(i, j));
      r.pressure_force += eps_f * (p(i, j - 1) - p(i, j)) * kDx;
      r.gas_weight += eps_f * kRho * kGravity * kDx * kDy;
    }
    // The wall shear of the solver's stress: tau_xy at a wall corner is mu (dv/dx) with the
    // mirrored ghost v = -v, i.e. mu 2 v / dx, on each wall, over the face's height dy.
    r.wall_shear += kMu * 2.0 * (f.v[f.v_index(0, j)] + f.v[f.v_index(kNx - 1, j)]) / kDx * kDy;
  }
  // The CV's ends are the cell rows kCvBottom and kCvTop: momentum flux and normal viscous stress
  // there (eps_g = 1 at both ends; tau_yy = 2 mu dv/dy - (2/3) mu div u, div u = 0 there).
  const auto end_terms = [&](int j, double& flux, double& tau) {
    flux = tau = 0;
    for (int i = 0; i < kNx; ++i) {
      const double vc = CellV(f, i, j);
      flux += kRho * eps(i, j) * vc * vc * kDx;
      tau += 2.0 * kMu * (f.v[f.v_index(i, j + 1)] - f.v[f.v_index(i, j)]) / kDy * kDx;
    }
  };
  double flux_top = 0, flux_bottom = 0, tau_top = 0, tau_bottom = 0;
  end_terms(kCvTop, flux_top, tau_top);
  end_terms(kCvBottom, flux_bottom, tau_bottom);
  r.momentum_flux = flux_top - flux_bottom;
  r.normal_viscous = tau_top - tau_bottom;
  return r;
}

void Print(Coupling what, double dt, const BlockFlow& r) {
  std::printf(
      "%s dt %.0e s: split %.6f, dp %.6f Pa, drag %.6e N/m, pressure force %.6e, wall %.6e, "
      "weight %.6e, flux %.3e, tau_yy %.3e, steadiness %.2e\n",
      Name(what), dt, r.flow_split, r.pressure_drop, r.drag, r.pressure_force, r.wall_shear,
      r.gas_weight, r.momentum_flux, r.normal_viscous, r.steadiness);
}

// RunBlock once per (dt, coupling) for the whole test program.
const BlockFlow& Block(double dt, Coupling coupling) {
  static std::map<std::pair<double, Coupling>, BlockFlow> runs;
  const auto key = std::make_pair(dt, coupling);
  auto it = runs.find(key);
  if (it == runs.end()) it = runs.emplace(key, RunBlock(dt, coupling)).first;
  return it->second;
}

// The reference: explicit coupling at dt = 1e-5 s, a nineteenth of its stability limit, where the
// exchange is exact step by step.
const BlockFlow& ExplicitReference() { return Block(1e-5, Coupling::kExplicit); }

class GasDragCoupling : public ::testing::TestWithParam<Coupling> {};

// The steady state of the point-implicit coupling solves R - S / (eps_f rho) = grad p / rho
// whatever dt (gas_solver.cpp, UpdateDragDamping): the flow split, the pressure drop across the
// block and the drag on it may differ from the explicit solution only by the donor-cell diffusion,
// whose share of the momentum balance is below 0.6% x 0.6% (header). A coupling that damps the
// predictor by d_f = 1 / (1 + dt beta / (eps rho)) but not the pressure correction makes the gas
// feel d_f S: measured on this channel, the flow through the block then rises from 2.46% of the
// total (explicit) to 2.64% at 1e-5 s and 8.80% at 4e-4 s, and the deposited drag exceeds what
// the gas balance holds by 2% and 47% of the pressure force.
TEST_P(GasDragCoupling, FrozenBlockSteadyFlowIsIndependentOfTheStep) {
  const BlockFlow& ref = ExplicitReference();
  Print(Coupling::kExplicit, 1e-5, ref);
  ASSERT_LT(ref.steadiness, 1e-6);
  // The block must carry a real share of the pressure force for the test to mean anything: its
  // drag is over a third of the force on the CV, the walls and the gas weight the rest.
  ASSERT_GT(ref.drag, 0.3 * ref.pressure_force);
  ASSERT_GT(ref.flow_split, 0.01);
  for (double dt : {1e-5, 3e-5, 1e-4, 2e-4, 4e-4}) {
    const BlockFlow& r = Block(dt, GetParam());
    Print(GetParam(), dt, r);
    EXPECT_LT(r.steadiness, 1e-6) << dt;
    EXPECT_NEAR(r.flow_split / ref.flow_split, 1.0, 5e-3) << dt;
    EXPECT_NEAR(r.pressure_drop / ref.pressure_drop, 1.0, 5e-3) << dt;
    EXPECT_NEAR(r.drag / ref.drag, 1.0, 5e-3) << dt;
  }
}

// Steady y-momentum of the gas in the CV between the rows kCvBottom and kCvTop (sum of the
// discrete Eq. 7 over its v-faces, times dx dy): the pressure force equals the drag reaction of
// the block, the wall friction and the gas weight, plus the net momentum flux and normal viscous
// stress through the CV's ends. The last two are computed from cell-centre values, not with the
// solver's own donor-cell fluxes, so they close the balance only to their own truncation error:
// they are ~0.6% of the pressure force (rho U^2 W against a few Pa x W), and differ from the
// solver's terms by O(h^2) of that. Closure to 1e-3 of the pressure force is asked.
TEST_P(GasDragCoupling, FrozenBlockGasMomentumBalanceCloses) {
  for (double dt : {1e-5, 4e-4}) {
    const BlockFlow& r = Block(dt, GetParam());
    Print(GetParam(), dt, r);
    const double rhs = r.drag + r.wall_shear + r.gas_weight + r.momentum_flux - r.normal_viscous;
    EXPECT_NEAR(r.pressure_force / rhs, 1.0, 1e-3) << dt;
  }
}

INSTANTIATE_TEST_SUITE_P(Projections, GasDragCoupling,
                         ::testing::Values(Coupling::kPartialElimination, Coupling::kIncremental),
                         [](const ::testing::TestParamInfo<Coupling>& param_info) {
                           return param_info.param == Coupling::kIncremental ? "Incremental"
                                                                             : "PartialElimination";
                         });

}  // namespace
}  // namespace riser::solver
