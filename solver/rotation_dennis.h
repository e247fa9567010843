// Particle spin decay by the rotational drag of Dennis, Singh & Ingham (1980), replacing Eq. (17)
// of the seed paper.
//
// Eq. (17) as printed, (m d^2 / 10) d(omega)/dt = (rho_s d^2 / 64) (6.45 / Re_w + 32.1 / Re_w)
// |omega| omega, has four misprints: the gas density belongs where rho_s stands, the torque scales
// with d^5 (the printed d^2 is not even dimensionally a torque), the first term of Dennis' torque
// coefficient is 6.45 / sqrt(Re_w), and the torque opposes the spin (minus sign). Used here:
//   (m d^2 / 10) d(omega)/dt = -(rho_g d^5 / 64) C_R |omega| omega,
//   C_R = 6.45 / sqrt(Re_w) + 32.1 / Re_w,   Re_w = rho_g d^2 |omega| / (4 mu_g),
// i.e. T = (rho_g / 2) (d/2)^5 C_R omega^2, Dennis' definition of the torque coefficient with the
// Reynolds number of the equator speed omega d/2 and radius d/2. With m = rho_s pi d^3 / 6 this is
//   d(omega)/dt = -2 (k + q sqrt|omega|) omega,   and with s = sqrt|omega|:  ds/dt = -k s - q s^2,
//   k = (15 rho_g / (32 pi rho_s)) 128.4 mu / (rho_g d^2) = 1926 mu / (32 pi rho_s d^2),
//   q = (15 rho_g / (32 pi rho_s)) 12.9 sqrt(mu / rho_g) / d,
// a Bernoulli equation with the exact solution
//   s(t) = s0 e^(-k t) / (1 + (q / k) s0 (1 - e^(-k t))),
// which is what SpinAfter integrates (exact for any dt, so unconditionally stable).
// Note: at Re_w -> 0 Dennis' fit gives 32.1 / Re_w, 0.64 of the Stokes torque pi mu d^3 omega
// (C_R = 16 pi / Re_w); the fit is meant for Re_w of order 10 to 1000. Kept because the paper cites
// it.
#pragma once

#include <cmath>

namespace riser::solver {

// Dennis et al. rotational drag coefficient C_R = 6.45 / sqrt(Re_w) + 32.1 / Re_w.
inline double DennisRotationalDragCoefficient(double re_omega) {
  return 6.45 / std::sqrt(re_omega) + 32.1 / re_omega;
}

// Rates of the spin decay ds/dt = -k s - q s^2, s = sqrt|omega| (header comment).
struct DennisSpinRates {
  double k_per_s = 0;       // linear rate k [1/s]
  double q_per_sqrt_s = 0;  // rate of the sqrt(Re_w) term q [1/sqrt(s)]
};

// Rates k and q of the corrected Eq. (17) for particle density rho_s, gas rho_g, diameter d, mu.
inline DennisSpinRates DennisRates(double rho_s, double rho_g, double d, double mu) {
  constexpr double kPi = 3.14159265358979323846;
  const double c = 15.0 * rho_g / (32.0 * kPi * rho_s);
  return {c * 128.4 * mu / (rho_g * d * d), c * 12.9 * std::sqrt(mu / rho_g) / d};
}

// The parts of the exact solution that depend on dt only, shared by all parcels of a step.
struct DennisSpinStep {
  double decay = 1;               // e^(-k dt) [-]
  double one_minus_e_over_k = 0;  // (1 - e^(-k dt)) / k [s]
  double q_per_sqrt_s = 0;        // q [1/sqrt(s)]
};

inline DennisSpinStep MakeSpinStep(const DennisSpinRates& r, double dt) {
  const double kdt = r.k_per_s * dt;
  // (1 - e) / k written with expm1 so that k -> 0 stays accurate.
  return {std::exp(-kdt), kdt > 1e-8 ? -std::expm1(-kdt) / r.k_per_s : dt, r.q_per_sqrt_s};
}

// Angular velocity [rad/s] after one step of free decay under the corrected Eq. (17), exact.
// Branch-free (a select at omega = 0, which returns +0), so that StepBlock (parcel_series.h) runs
// it in packets.
inline double SpinAfter(double omega, const DennisSpinStep& st) {
  const double s0 = std::sqrt(std::abs(omega));
  const double s = s0 * st.decay / (1.0 + st.q_per_sqrt_s * s0 * st.one_minus_e_over_k);
  const double after = std::copysign(s * s, omega);
  return omega == 0.0 ? 0.0 : after;
}

// The same for a single dt.
inline double SpinAfter(double omega, double dt, const DennisSpinRates& r) {
  return SpinAfter(omega, MakeSpinStep(r, dt));
}

}  // namespace riser::solver
