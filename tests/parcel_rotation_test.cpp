// Spin decay by Dennis' rotational drag (corrected Eq. 17).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "solver/fields.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"
#include "solver/rotation_dennis.h"

namespace riser::solver {
namespace {

constexpr double kD = 1e-4, kRhoS = 1700, kRhoG = 1.2, kMu = 1.5e-5;

// The corrected Eq. (17) written from its parts, independently of DennisRates:
// (m d^2 / 10) dw/dt = -(rho_g d^5 / 64) C_R(Re_w) |w| w, Re_w = rho_g d^2 |w| / (4 mu).
double SpinRate(double w) {
  if (w == 0.0) return 0.0;
  const double m = kRhoS * std::numbers::pi / 6.0 * kD * kD * kD;
  const double re = kRhoG * kD * kD * std::abs(w) / (4.0 * kMu);
  const double torque =
      kRhoG * std::pow(kD, 5) / 64.0 * DennisRotationalDragCoefficient(re) * std::abs(w) * w;
  return -torque / (m * kD * kD / 10.0);
}

// Classical RK4 reference for the ODE above.
double Rk4(double w, double t_end, int steps) {
  const double h = t_end / steps;
  for (int s = 0; s < steps; ++s) {
    const double k1 = SpinRate(w);
    const double k2 = SpinRate(w + 0.5 * h * k1);
    const double k3 = SpinRate(w + 0.5 * h * k2);
    const double k4 = SpinRate(w + h * k3);
    w += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return w;
}

TEST(ParcelRotation, SpinDecaysAsDennisLawPredicts) {
  // Derivation (rotation_dennis.h): with s = sqrt|w| the ODE is ds/dt = -k s - q s^2, with
  //   k = 15 * 128.4 mu / (32 pi rho_s d^2) = 16.904 1/s and
  //   q = (15 rho_g / (32 pi rho_s)) 12.9 sqrt(mu / rho_g) / d = 0.048036 1/sqrt(s)
  // for the Table 1 particle, solved by s(t) = s0 e^(-kt) / (1 + (q/k) s0 (1 - e^(-kt))).
  // w0 = 1e5 rad/s gives Re_w = 20, inside Dennis' range; there q s0 = 15.2 is comparable to k, so
  // both terms matter. The driver (periodic box, still gas) must follow the RK4 solution of the
  // ODE to 1e-9 at dt = 1 ms and at dt = 50 ms (exact integration: no dt dependence).
  const DennisSpinRates r = DennisRates(kRhoS, kRhoG, kD, kMu);
  EXPECT_NEAR(r.k_per_s, 16.904361, 1e-5);
  EXPECT_NEAR(r.q_per_sqrt_s, 0.0480362, 1e-6);
  const double w0 = 1e5;
  for (double dt : {1e-3, 5e-2}) {
    Grid g;
    g.nx = g.ny = 2;
    g.width_m = g.height_m = 0.02;
    g.periodic_x = g.periodic_y = true;
    ParcelPushConfig cfg;
    cfg.boundary = ParcelBoundary::kPeriodic;
    cfg.gravity = 0;
    ParcelPush push(cfg, g);
    GasFields f(g);
    Parcels P;
    P.push_back(0.01, 0.01, 0, 0, w0, 0);
    P.push_back(0.01, 0.01, 0, 0, -w0, 1);  // odd in w
    double t = 0;
    for (int s = 0; s < static_cast<int>(std::lround(0.3 / dt)); ++s) {
      push.Step(P, f, dt, s, t);
      t += dt;
      if (s % 10 == 9 || dt > 1e-2) {
        const double ref = Rk4(w0, t, 20000);
        EXPECT_NEAR(P.omega[0] / ref, 1.0, 1e-9) << "t = " << t;
        EXPECT_EQ(P.omega[1], -P.omega[0]);
      }
    }
    const double s0 = std::sqrt(w0), e = std::exp(-r.k_per_s * t);
    const double closed = std::pow(s0 * e / (1 + r.q_per_sqrt_s / r.k_per_s * s0 * (1 - e)), 2);
    std::printf(
        "dt %g: omega(%.2f s) = %.6g rad/s, closed form %.6g, RK4 %.6g (pure linear decay "
        "e^(-2kt) would give %.6g)\n",
        dt, t, P.omega[0], closed, Rk4(w0, t, 20000), w0 * std::exp(-2 * r.k_per_s * t));
    EXPECT_NEAR(P.omega[0] / closed, 1.0, 1e-12);
  }
}

TEST(ParcelRotation, SwitchOffKeepsSpin) {
  Grid g;
  g.nx = g.ny = 2;
  g.width_m = g.height_m = 0.02;
  ParcelPushConfig cfg;
  cfg.boundary = ParcelBoundary::kPeriodic;
  cfg.rotation = false;
  ParcelPush push(cfg, g);
  GasFields f(g);
  Parcels P;
  P.push_back(0.01, 0.01, 0, 0, 123.0, 0);
  push.Step(P, f, 1e-3, 0, 0);
  EXPECT_EQ(P.omega[0], 123.0);
}

}  // namespace
}  // namespace riser::solver
