// Laminar gas_channel scene: plane Poiseuille flow of the gas phase alone (Sec. 3.1, Eq. 6-9),
// mass conservation through inlet and pressure outlet, and bitwise determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#if defined(_OPENMP)
#include <omp.h>
#endif

#include "solver/errors.h"
#include "solver/scene_gas_channel.h"

namespace riser::solver {
namespace {

// The validated gas_channel case, as in cases/gas_channel.textproto: W = 0.01 m, H = 0.2 m,
// U = 0.05 m/s, rho = 1.2 kg/m^3, mu = 1.5e-5 Pa s -> Re = rho U W / mu = 40; 16 x 128 cells,
// p_out = 101325 Pa, adaptive dt (cfl 0.5, 1e-6 .. 5e-3 s), LES off (laminar), from rest.
CaseParams ChannelCase() {
  CaseParams p;
  p.name = "gas_channel";
  p.scene = Scene::kGasChannel;
  p.width_m = 0.01;
  p.height_m = 0.2;
  p.nx = 16;
  p.ny = 128;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 0.05;
  p.outlet_pressure_pa = 101325.0;
  p.gravity = 9.81;
  p.models.les = false;
  p.adaptive_dt = true;
  p.cfl = 0.5;
  p.dt_min_s = 1e-6;
  p.dt_max_s = 5e-3;
  p.end_time_s = 10.0;
  return p;
}

GasFields FieldsFor(const CaseParams& p) {
  Grid g;
  g.nx = p.nx;
  g.ny = p.ny;
  g.width_m = p.width_m;
  g.height_m = p.height_m;
  return GasFields(g);
}

// One steady channel run shared by the tests of this suite (about 300 steps).
class GasChannel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    params_ = std::make_unique<CaseParams>(ChannelCase());
    fields_ = std::make_unique<GasFields>(FieldsFor(*params_));
    result_ = std::make_unique<GasChannelResult>(RunGasChannel(*params_, *fields_));
  }
  static void TearDownTestSuite() {
    result_.reset();
    fields_.reset();
    params_.reset();
  }
  static std::unique_ptr<CaseParams> params_;
  static std::unique_ptr<GasFields> fields_;
  static std::unique_ptr<GasChannelResult> result_;
};
std::unique_ptr<CaseParams> GasChannel::params_;
std::unique_ptr<GasFields> GasChannel::fields_;
std::unique_ptr<GasChannelResult> GasChannel::result_;

TEST_F(GasChannel, ReachesSteadyState) {
  // Fixed-flux start-up decays like exp(-nu k^2 t) with k h = 4.493 (tan kh = kh), h = W/2:
  // nu k^2 = 1.25e-5 * (4.493 / 0.005)^2 = 10.1 /s, so a 1e-7 residual takes ~2 s, not 30 s.
  EXPECT_TRUE(result_->steady) << "not steady after " << result_->time_s << " s";
  EXPECT_LT(result_->time_s, 5.0);
}

TEST_F(GasChannel, PoiseuilleProfile) {
  // Plane Poiseuille: v(x) = 6 U x (W - x) / W^2, so v_max / v_mean = 1.5.
  // Discrete MAC solution with mirrored ghost (v_-1 = -v_0): v_i = a [x_i (x_i - W) - dx^2/4]
  // exactly (the second difference of a quadratic is exact; the ghost condition fixes the
  // constant). Its cell-centre maximum (x = W/2 -+ dx/2) is -a W^2/4, its mean
  // -a (W^2/6 + dx^2/3), so the ratio is 1.5 / (1 + 2 / nx^2) = 1.48837 for nx = 16 (-0.78%).
  const std::vector<double>& v = result_->v_outlet;
  const double vmax = *std::max_element(v.begin(), v.end());
  double vmean = 0;
  for (double x : v) vmean += x / static_cast<double>(v.size());
  const double ratio = vmax / vmean;
  const double n = params_->nx;
  RecordProperty("u_max_over_u_mean", std::to_string(ratio));
  EXPECT_NEAR(ratio, 1.5, 0.015);                       // 1%: the accuracy asked of the channel
  EXPECT_NEAR(ratio, 1.5 / (1 + 2 / (n * n)), 1.5e-4);  // the discrete prediction, 0.01%
  // The outlet mean is the superficial velocity (eps_g = 1): continuity, to the pressure
  // tolerance (1e-10 of U/h per cell, accumulated over 128 rows).
  EXPECT_NEAR(vmean, params_->superficial_velocity, 1e-9 * params_->superficial_velocity);
}

TEST_F(GasChannel, PoiseuillePressureDrop) {
  // Between the centres of rows 64 and 120 (L = 56 dy = 0.0875 m, developed: the entrance length
  // ~0.04 Re D_h / 2 ~ 0.016 m): p_64 - p_120 = rho g L + 12 mu U L / W^2
  //   = 1.2 * 9.81 * 0.0875 + 12 * 1.5e-5 * 0.05 * 0.0875 / 1e-4 = 1.03005 + 0.007875 Pa.
  // The viscous part is 0.76% of the total: the hydrostatic part must be removed exactly, which
  // is why the solve is in gauge pressure p - p_out. Discrete: from the profile above,
  // G = 12 mu U / (W^2 (1 + 2 / nx^2)), i.e. -0.78% for nx = 16.
  const int j1 = 64, j2 = 120;
  const double L = result_->y_m[j2] - result_->y_m[j1];
  const double viscous =
      result_->p_mean[j1] - result_->p_mean[j2] - params_->rho_g * params_->gravity * L;
  const double W = params_->width_m;
  const double expect = 12 * params_->mu_g * params_->superficial_velocity * L / (W * W);
  RecordProperty("viscous_pressure_drop_pa", std::to_string(viscous));
  EXPECT_NEAR(viscous / expect, 1.0, 0.02);
  const double n = params_->nx;
  EXPECT_NEAR(viscous / expect, 1.0 / (1 + 2 / (n * n)), 1e-3);
}

TEST_F(GasChannel, OutflowEqualsInflowAtSteadyState) {
  // eps_g = 1 and constant: the sum of D(eps u) over all cells is outflow - inflow, and every
  // cell's D is the pressure solve's residual (~1e-12 of the throughput).
  const GasChannelSample& last = result_->history.back();
  const double in = params_->rho_g * params_->superficial_velocity * params_->width_m;
  EXPECT_NEAR(last.inflow_kg_s_m, in, 1e-15);  // rho U W = 6e-4 kg/(s m)
  EXPECT_LT(std::abs(last.outflow_kg_s_m - last.inflow_kg_s_m) / last.inflow_kg_s_m, 1e-10);
}

TEST_F(GasChannel, DivergenceBelowSolverToleranceEveryStep) {
  // The continuity residual of a cell, times dy / U, is the cell's flux imbalance relative to the
  // throughput; the pressure tolerance is 1e-10 relative.
  const double scale = params_->height_m / params_->ny / params_->superficial_velocity;
  EXPECT_LT(result_->max_divergence_linf * scale, 1e-10);
  for (const GasChannelSample& s : result_->history) {
    ASSERT_LT(s.divergence_linf * scale, 1e-10) << "t = " << s.time_s;
  }
}

TEST(Gas, ChannelRunIsBitwiseDeterministic) {
  // Same case twice, 0.5 s (about 75 steps): identical bits in u, v, p and mu_t (LES on).
  CaseParams p = ChannelCase();
  p.end_time_s = 0.5;
  p.models.les = true;
  p.les_cv = 0.05;
  GasChannelOptions o;
  o.steady_tolerance = 0;
  GasFields a = FieldsFor(p);
  GasFields b = FieldsFor(p);
  RunGasChannel(p, a, o);
  RunGasChannel(p, b, o);
  auto same = [](const std::vector<double>& x, const std::vector<double>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0;
  };
  EXPECT_TRUE(same(a.u, b.u));
  EXPECT_TRUE(same(a.v, b.v));
  EXPECT_TRUE(same(a.p, b.p));
  EXPECT_TRUE(same(a.mu_t, b.mu_t));
}

#if defined(_OPENMP)
TEST(Gas, SameBitsWithOneAndTwoThreads) {
  // riser_solver links OpenMP and Eigen's CG parallelises its sparse products by rows (no
  // reductions across threads), so the thread count must not change a bit. Checked for the
  // default method and for CG + IncompleteCholesky, 0.2 s of the channel with LES on.
  CaseParams p = ChannelCase();
  p.end_time_s = 0.2;
  p.models.les = true;
  for (PressureMethod m : {PressureMethod::kCgLaggedLdlt, PressureMethod::kCgIncompleteCholesky}) {
    GasChannelOptions o;
    o.steady_tolerance = 0;
    o.solver.pressure_method = m;
    GasFields a = FieldsFor(p);
    GasFields b = FieldsFor(p);
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    RunGasChannel(p, a, o);
    omp_set_num_threads(2);
    RunGasChannel(p, b, o);
    omp_set_num_threads(threads);
    EXPECT_EQ(std::memcmp(a.v.data(), b.v.data(), a.v.size() * sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(a.p.data(), b.p.data(), a.p.size() * sizeof(double)), 0);
  }
}
#endif

}  // namespace
}  // namespace riser::solver
