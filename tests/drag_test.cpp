#include "solver/drag_difelice.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace riser::solver {
namespace {

// Force balance residual at speed w: (pi/8) C_d0(Re) rho_g d^2 w^2 - (pi/6) d^3 (rho_s - rho_g) g.
double NetForce(double w, double rho_s, double rho_g, double d, double mu, double g) {
  const double re = rho_g * d * w / mu;
  return std::numbers::pi / 8.0 * DallavalleCd(re) * rho_g * d * d * w * w -
         std::numbers::pi / 6.0 * d * d * d * (rho_s - rho_g) * g;
}

TEST(Drag, TerminalVelocityBalancesWeightForTable1Particle) {
  // Table 1: d = 0.1 mm, rho_s = 1700, rho_g = 1.2, mu = 1.5e-5. The closed-form root must zero the
  // force balance; Re_t = rho_g d w / mu ~ 3.5 lies in Dallavalle's intermediate regime, so the
  // speed is below Stokes' rho_s g d^2 / (18 mu) = 0.618 m/s.
  const double w = TerminalVelocity(1700, 1.2, 1e-4, 1.5e-5, 9.81);
  const double weight = std::numbers::pi / 6.0 * 1e-12 * (1700 - 1.2) * 9.81;
  EXPECT_LT(std::abs(NetForce(w, 1700, 1.2, 1e-4, 1.5e-5, 9.81)), 1e-12 * weight);
  EXPECT_LT(w, 1700 * 9.81 * 1e-8 / (18 * 1.5e-5));
  EXPECT_GT(w, 0.3);
}

TEST(Drag, TerminalVelocityApproachesCreepingFlowLimit) {
  // As Re -> 0, C_d0 -> 4.8^2 / Re = 23.04 / Re, so w -> (rho_s - rho_g) g d^2 / (17.28 mu), which
  // is 18/17.28 = 1.0417 times Stokes' law. At d = 1 um Re ~ 1e-5 and the 0.63 term changes w by 2
  // * 0.63 / 4.8 * sqrt(Re) ~ 1e-3 relative.
  const double d = 1e-6;
  const double w = TerminalVelocity(1700, 1.2, d, 1.5e-5, 9.81);
  const double creeping = (1700 - 1.2) * 9.81 * d * d / (17.28 * 1.5e-5);
  EXPECT_NEAR(w / creeping, 1.0, 2e-3);
}

TEST(Drag, DallavalleAndDiFeliceValues) {
  // Eq. (14) at Re = 1: (0.63 + 4.8)^2 = 29.4849. Eq. (16) at Re = 10^1.5: exponent at its minimum
  // 3.7 - 0.65 = 3.05; far from it (Re = 1e-3 or 1e6) it tends to 3.7.
  EXPECT_NEAR(DallavalleCd(1.0), 29.4849, 1e-12);
  EXPECT_NEAR(DiFeliceExponent(std::pow(10.0, 1.5)), 3.05, 1e-12);
  EXPECT_NEAR(DiFeliceExponent(1e-3), 3.7 - 0.65 * std::exp(-0.5 * 4.5 * 4.5), 1e-12);
  EXPECT_NEAR(StokesRelaxationTime(1700, 1e-4, 1.5e-5), 1700 * 1e-8 / (18 * 1.5e-5), 1e-15);
}

// The vectorised block form (Eigen packet log/exp/sqrt) is the scalar law to rounding: over the
// riser's range (eps_g from the packing bound 0.37 to 1, slip from 0 to 10 m/s, Re_s from 0 to
// ~80) K and ln(eps_g) agree to 1e-14 relative, a few ulp of each of the five transcendental steps.
// At eps_g = 1 the voidage factor is exactly 1 and at zero slip delta is exactly 3.7 in both.
TEST(Drag, BlockDragLawEqualsTheScalarLawToSinglePrecision) {
  // The block evaluates the voidage factor f = eps_g^(2 - delta) in float (drag_difelice.h). Its
  // exponent z = (2 - delta) ln eps_g has |z| <= 2.35 |ln 0.37| = 2.34 over eps_g in [0.37, 1];
  // ln eps_g rounded to float (u = 2^-24 = 6e-8) and Eigen's float log and exp (a few ulp each)
  // give z to about |z| * 4u + 4u, and f to e^(dz) - 1 ~ 2.3e-6 at worst, delta's own error
  // (0.65 G times the error of a^2 / 2) adding below that. So 3e-6 relative bounds K; the
  // Cd part is double and agrees to rounding, which the eps_g = 1 slots (f = 1 exactly) check.
  const double d = 1e-4, rho_g = 1.2, mu = 1.5e-5;
  alignas(16) double eps[kDragBlock], slip[kDragBlock], slip_sq[kDragBlock], k[kDragBlock];
  int checked = 0;
  double worst = 0.0;
  for (int pass = 0; pass < 40; ++pass) {
    for (int q = 0; q < kDragBlock; ++q) {
      const double t = (pass * kDragBlock + q) / (40.0 * kDragBlock);  // in [0, 1)
      eps[q] = q % 7 == 0 ? 1.0 : 0.37 + 0.63 * std::fmod(t * 7.31, 1.0);
      // The block takes |slip|^2 and its sqrt (correctly rounded) is the slip the scalar law gets.
      slip_sq[q] = q % 11 == 0 ? 0.0 : 100.0 * std::pow(std::fmod(t * 3.17, 1.0), 6);
      slip[q] = std::sqrt(slip_sq[q]);
    }
    DiFeliceDragCoefficientBlock(d, rho_g, mu, eps, slip_sq, k);
    for (int q = 0; q < kDragBlock; ++q) {
      const double ref = DiFeliceDragCoefficient(d, rho_g, mu, eps[q], slip[q]);
      ASSERT_GT(ref, 0.0);
      const double rel = std::abs(k[q] / ref - 1.0);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 3e-6) << "eps_g " << eps[q] << " slip " << slip[q];
      if (eps[q] == 1.0) {
        EXPECT_NEAR(k[q] / ref, 1.0, 1e-15) << "eps_g = 1: no float factor, slip " << slip[q];
      }
      ++checked;
    }
  }
  std::printf("block drag law against the double scalar law: worst relative difference %.3g\n",
              worst);
  EXPECT_EQ(checked, 40 * kDragBlock);
}

}  // namespace
}  // namespace riser::solver
