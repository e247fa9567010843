// One binary collision of the three-parameter hard-sphere model (solver/collision_hard_sphere.h):
// conservation laws, the energy lost in each regime, Walton's sliding/sticking boundary and the
// in-plane impact distribution. Unit mass m = 1 throughout; I = m d^2 / 10.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "solver/collision_hard_sphere.h"
#include "solver/rng.h"

namespace riser::solver {
namespace {

constexpr double kD = 1e-4;  // diameter [m]

HardSphereModel TableOneModel() {  // Table 1: e = 0.9, mu_f = 0.1, beta0 = 0.3
  HardSphereModel m;
  m.e = 0.9;
  m.mu_f = 0.1;
  m.beta0 = 0.3;
  m.radius_m = 0.5 * kD;
  m.inertia_factor = 0.1;
  m.rotation = true;
  return m;
}

struct Pair {
  double ui, vi, wi, uj, vj, wj;
};

// Kinetic energy per unit mass: 1/2 (u^2 + v^2) + 1/2 (I/m) w^2, I/m = d^2 / 10.
double Energy(const Pair& p) {
  const double k = 0.1 * kD * kD;
  return 0.5 * (p.ui * p.ui + p.vi * p.vi + p.uj * p.uj + p.vj * p.vj) +
         0.5 * k * (p.wi * p.wi + p.wj * p.wj);
}

Pair Apply(const Pair& p, const ImpulseChange& c) {
  return {p.ui + c.du, p.vi + c.dv, p.wi + c.domega, p.uj - c.du, p.vj - c.dv, p.wj + c.domega};
}

// A pair with normal n = (1, 0), relative normal speed gn and contact tangential speed gt.
Pair PairWith(double gn, double gt, double spin_share) {
  // g_t = (v_i - v_j) + r (w_i + w_j); put spin_share of gt into the spins.
  const double r = 0.5 * kD;
  const double w = spin_share * gt / (2.0 * r);
  return {0.3 + gn, 0.2 + (1.0 - spin_share) * gt, w, 0.3, 0.2, w};
}

TEST(Collision, ConservesMomentumExactly) {
  // Equal and opposite impulses (Eq. 18-19): the sum u_i + u_j changes only by rounding.
  const HardSphereModel m = TableOneModel();
  const CounterRng rng(7, RngPurpose::kInitialState);
  for (std::uint64_t k = 0; k < 10000; ++k) {
    double r[4], s[4];
    rng.Uniform4(0, k, 0, r);
    rng.Uniform4(0, k, 1, s);
    const Pair p{2 * r[0] - 1, 2 * r[1] - 1, (2 * r[2] - 1) / kD,
                 2 * r[3] - 1, 2 * s[0] - 1, (2 * s[1] - 1) / kD};
    double nx, ny;
    ASSERT_TRUE(ImpactNormal(p.ui - p.uj, p.vi - p.vj, s[2], nx, ny));
    const Pair q = Apply(p, HardSphereImpulse(m, nx, ny, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj));
    EXPECT_NEAR(q.ui + q.uj, p.ui + p.uj, 1e-15);
    EXPECT_NEAR(q.vi + q.vj, p.vi + p.vj, 1e-15);
  }
}

TEST(Collision, ConservesAngularMomentumAboutTheOrigin) {
  // i at the origin, j at d n: L = x_i x v_i + x_j x v_j + (I/m)(w_i + w_j) is unchanged, which
  // checks the lever arm r = d/2 and the sign of Eq. (20)-(21).
  const HardSphereModel m = TableOneModel();
  const CounterRng rng(8, RngPurpose::kInitialState);
  const double k = 0.1 * kD * kD;
  for (std::uint64_t t = 0; t < 1000; ++t) {
    double r[4], s[4];
    rng.Uniform4(0, t, 0, r);
    rng.Uniform4(0, t, 1, s);
    const Pair p{2 * r[0] - 1, 2 * r[1] - 1, (2 * r[2] - 1) / kD,
                 2 * r[3] - 1, 2 * s[0] - 1, (2 * s[1] - 1) / kD};
    double nx, ny;
    ASSERT_TRUE(ImpactNormal(p.ui - p.uj, p.vi - p.vj, s[2], nx, ny));
    const Pair q = Apply(p, HardSphereImpulse(m, nx, ny, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj));
    auto L = [&](const Pair& a) { return kD * (nx * a.vj - ny * a.uj) + k * (a.wi + a.wj); };
    EXPECT_NEAR(L(q), L(p), 1e-18);
  }
}

TEST(Collision, SmoothEnergyLossIsNormalRestitution) {
  // mu_f = 0: dE = -(m/4)(1 - e^2) g_n^2 (reduced mass m/2), and g_n' = -e g_n.
  HardSphereModel m = TableOneModel();
  m.mu_f = 0;
  const Pair p = PairWith(2.0, 0.7, 0.5);
  const ImpulseChange c = HardSphereImpulse(m, 1, 0, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj);
  const Pair q = Apply(p, c);
  EXPECT_NEAR(Energy(q) - Energy(p), -0.25 * (1 - 0.81) * 4.0, 1e-14);  // -0.19
  EXPECT_NEAR(q.ui - q.uj, -0.9 * 2.0, 1e-14);
  EXPECT_EQ(c.domega, 0.0);
}

TEST(Collision, StickingFollowsTangentialRestitution) {
  // g_t / g_n = 0.2 < Walton's 3.5 mu (1 + e) / (1 + beta0) = 0.5115: sticking, g_t' = -beta0 g_t,
  // dE = -(m/4)(1 - e^2) g_n^2 - m (1 - beta0^2) g_t^2 / (4 q), q = 7/2:
  //    = -0.19 - (0.91)(0.16)/14 = -0.2004 for g_n = 2, g_t = 0.4.
  const HardSphereModel m = TableOneModel();
  const Pair p = PairWith(2.0, 0.4, 0.3);
  const ImpulseChange c = HardSphereImpulse(m, 1, 0, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj);
  EXPECT_EQ(c.regime, ContactRegime::kSticking);
  const Pair q = Apply(p, c);
  const double r = 0.5 * kD;
  const double gt_after = (q.vi - q.vj) + r * (q.wi + q.wj);
  EXPECT_NEAR(gt_after, -0.3 * 0.4, 1e-13);
  EXPECT_NEAR(Energy(q) - Energy(p), -0.19 - 0.91 * 0.16 / 14.0, 1e-13);
}

TEST(Collision, SlidingFollowsCoulombImpulse) {
  // g_t / g_n = 1 > 0.5115: sliding, |J_t| = mu_f |J_n| = 0.1 * 1.9 = 0.19 (g_n = 2, m = 1);
  // g_t' = g_t - 2 q |J_t| = 2 - 7 * 0.19 = 0.67; dE_t = 1/2 J_t (g_t + g_t') = -0.19 * 2.67 / 2.
  const HardSphereModel m = TableOneModel();
  const Pair p = PairWith(2.0, 2.0, 0.5);
  const ImpulseChange c = HardSphereImpulse(m, 1, 0, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj);
  EXPECT_EQ(c.regime, ContactRegime::kSliding);
  const Pair q = Apply(p, c);
  const double r = 0.5 * kD;
  EXPECT_NEAR((q.vi - q.vj) + r * (q.wi + q.wj), 2.0 - 7.0 * 0.19, 1e-12);
  EXPECT_NEAR(Energy(q) - Energy(p), -0.19 - 0.5 * 0.19 * 2.67, 1e-12);
}

TEST(Collision, StickSlipBoundaryAtWaltonRatio) {
  // The boundary is where the sticking impulse (1 + beta0) g_t / (2 q) equals mu_f (1 + e) g_n / 2:
  // g_t / g_n = q mu_f (1 + e) / (1 + beta0) = 3.5 * 0.1 * 1.9 / 1.3 = 0.511538...
  const HardSphereModel m = TableOneModel();
  EXPECT_NEAR(StickSlipRatio(m), 3.5 * 0.1 * 1.9 / 1.3, 1e-15);
  const double rc = StickSlipRatio(m);
  const Pair below = PairWith(1.0, rc * (1 - 1e-9), 0.4);
  const Pair above = PairWith(1.0, rc * (1 + 1e-9), 0.4);
  const ImpulseChange a =
      HardSphereImpulse(m, 1, 0, below.ui, below.vi, below.wi, below.uj, below.vj, below.wj);
  const ImpulseChange b =
      HardSphereImpulse(m, 1, 0, above.ui, above.vi, above.wi, above.uj, above.vj, above.wj);
  EXPECT_EQ(a.regime, ContactRegime::kSticking);
  EXPECT_EQ(b.regime, ContactRegime::kSliding);
  EXPECT_NEAR(a.dv, b.dv, 1e-8);  // the impulse is continuous across the boundary
  // Without rotation q = 1: the boundary moves to mu_f (1 + e) / (1 + beta0) = 0.14615.
  HardSphereModel nr = m;
  nr.rotation = false;
  EXPECT_NEAR(StickSlipRatio(nr), 0.1 * 1.9 / 1.3, 1e-15);
}

TEST(Collision, RotationSwitchOffIgnoresSpin) {
  // rotation = false: spins neither enter g_c nor change; sticking gives v_t' = -beta0 v_t.
  HardSphereModel m = TableOneModel();
  m.rotation = false;
  const Pair p{1.0, 0.1, 5e4, 0.0, 0.0, -3e4};
  const ImpulseChange c = HardSphereImpulse(m, 1, 0, p.ui, p.vi, p.wi, p.uj, p.vj, p.wj);
  EXPECT_EQ(c.domega, 0.0);
  EXPECT_EQ(c.regime, ContactRegime::kSticking);  // 0.1 < 0.146
  const Pair q = Apply(p, c);
  EXPECT_NEAR(q.vi - q.vj, -0.3 * 0.1, 1e-14);
}

TEST(Collision, ImpactNormalHasUniformSineAndApproaches) {
  // b uniform on [-d, d] => sin a = (n x g^)_z... uniform on [-1, 1]: <sin^2 a> = 1/3,
  // <cos^2 a> = 2/3 (the in-plane factor of the energy loss), n . g >= 0, |n| = 1.
  const CounterRng rng(9, RngPurpose::kCollisionNormal);
  const int n = 200000;
  double s2 = 0;
  int bins[10] = {};
  for (int k = 0; k < n; ++k) {
    const double gx = std::cos(0.1 * k), gy = std::sin(0.1 * k);
    double nx, ny;
    ASSERT_TRUE(ImpactNormal(gx, gy, rng.Uniform(0, k, 0), nx, ny));
    EXPECT_NEAR(nx * nx + ny * ny, 1.0, 1e-14);
    const double cos_a = nx * gx + ny * gy;
    const double sin_a = gx * ny - gy * nx;
    EXPECT_GE(cos_a, 0.0);
    s2 += sin_a * sin_a;
    ++bins[std::min(9, static_cast<int>((sin_a + 1.0) * 5.0))];
  }
  // sd of sin^2 for uniform sin: sqrt(1/5 - 1/9) = 0.298; 5 sigma of the mean: 0.0033.
  EXPECT_NEAR(s2 / n, 1.0 / 3.0, 0.0034);
  double chi2 = 0;
  for (int b : bins) chi2 += (b - n / 10.0) * (b - n / 10.0) / (n / 10.0);
  EXPECT_LT(chi2, 27.9);  // chi^2, 9 dof, p = 0.001
}

}  // namespace
}  // namespace riser::solver
