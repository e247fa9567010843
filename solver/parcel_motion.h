// Translational motion of one particle over one time step, Eq. (12) of the seed paper:
//   m dv/dt = f_d - (pi/6) d^3 grad p + m g,   f_d = K (u_g - v)   (Eq. 13-16, drag_difelice.h).
// Per unit mass: dv/dt = (u_g - v) / tau + a, with tau = m / K and a = -grad p / rho_s + g.
//
// Schemes (CaseParams::models.drag_integration):
//  - kExponential: K is frozen at its start-of-step value (slip, eps_g, Re of the step start) and
//    the linear ODE is integrated exactly over dt:
//      v1 = v0 E + u_g (1 - E) + a dt phi1,               E = exp(-h), h = dt / tau,
//      x1 = x0 + dt [v0 phi1 + u_g (1 - phi1)] + a dt^2 phi2,
//      phi1 = (1 - E) / h,  phi2 = (h - 1 + E) / h^2.
//    Unconditionally stable (|E| < 1 for any dt); its fixed point is the exact terminal velocity
//    K(w) w = m g' of the nonlinear law. Translate takes K as given; the driver (ParcelPush)
//    re-evaluates K at the step-averaged slip and repeats the step when dt K / m is not small
//    (Picard corrector, docs/parcels.md), which keeps the trajectory accurate at dt >> tau.
//  - kExplicitEuler: v1 = v0 + dt ((u_g - v0) / tau + a), x1 = x0 + dt v0. Stable only while
//    dt < 2 m / (d f_d / d v) (2 tau at low Re); kept for the stability test.
// Both return the drag impulse on the particle over the step, J = m (v1 - v0) - m a dt, so that
// depositing -J / dt on the gas exchanges exactly the momentum the particle gained from drag.
#pragma once

#include <cmath>

#include "solver/case_params.h"

namespace riser::solver {

// Particle state after one step and the drag impulse it received.
struct TranslationStep {
  double x = 0, y = 0;    // position [m]
  double u = 0, v = 0;    // velocity [m/s]
  double jx = 0, jy = 0;  // drag impulse on one real particle during the step [N s]
};

// phi1 = (1 - e^-h) / h and phi2 = (h - 1 + e^-h) / h^2. Below h = 1/16 (the riser runs at
// h ~ 0.003) by their Taylor series, phi1 = sum_k (-h)^k / (k+1)!, phi2 = sum_k (-h)^k / (k+2)!,
// to k = 7: the first omitted terms are h^8 / 9! < 7e-16 and h^8 / 10! < 7e-17 relative to phi1 ~ 1
// and phi2 ~ 1/2, i.e. below one rounding, and the polynomial avoids both the cancellation of the
// closed forms at small h and a libm expm1 call per parcel and step.
inline constexpr double kExponentialSeriesMaxH = 0.0625;

inline void ExponentialPhiSeries(double h, double& phi1, double& phi2) {
  constexpr double c2 = 1.0 / 2, c3 = 1.0 / 6, c4 = 1.0 / 24, c5 = 1.0 / 120, c6 = 1.0 / 720,
                   c7 = 1.0 / 5040, c8 = 1.0 / 40320, c9 = 1.0 / 362880;
  phi1 = 1.0 - h * (c2 - h * (c3 - h * (c4 - h * (c5 - h * (c6 - h * (c7 - h * c8))))));
  phi2 = c2 - h * (c3 - h * (c4 - h * (c5 - h * (c6 - h * (c7 - h * (c8 - h * c9))))));
}

inline void ExponentialPhi(double h, double& phi1, double& phi2) {
  if (h < kExponentialSeriesMaxH) {
    ExponentialPhiSeries(h, phi1, phi2);
    return;
  }
  const double one_minus_e = -std::expm1(-h);
  phi1 = one_minus_e / h;
  phi2 = (h - one_minus_e) / (h * h);
}

// The kExponential step for given h = dt K / m and its phi1, phi2 (Translate below). Straight-line
// arithmetic, so that StepBlock (parcel_series.h) can run it over a block of parcels in packets
// with the same bits as one parcel at a time.
inline TranslationStep TranslateExponential(double x, double y, double u, double v, double ug,
                                            double vg, double ax, double ay, double h, double phi1,
                                            double phi2, double m, double dt) {
  TranslationStep s;
  const double decay = 1.0 - h * phi1;  // e^-h, consistent with phi1
  s.u = u * decay + ug * (h * phi1) + ax * dt * phi1;
  s.v = v * decay + vg * (h * phi1) + ay * dt * phi1;
  s.x = x + dt * (u * phi1 + ug * (1.0 - phi1)) + ax * dt * dt * phi2;
  s.y = y + dt * (v * phi1 + vg * (1.0 - phi1)) + ay * dt * dt * phi2;
  s.jx = m * ((s.u - u) - ax * dt);
  s.jy = m * ((s.v - v) - ay * dt);
  return s;
}

// Eq. (12) over dt for one particle of mass m [kg] at (x, y) with velocity (u, v), gas velocity
// (ug, vg), non-drag acceleration (ax, ay) [m/s^2] and drag rate inv_tau = K / m [1/s].
inline TranslationStep Translate(double x, double y, double u, double v, double ug, double vg,
                                 double ax, double ay, double inv_tau, double m, double dt,
                                 DragIntegration scheme) {
  if (scheme == DragIntegration::kExponential) {
    const double h = dt * inv_tau;
    double phi1 = 1, phi2 = 0.5;
    ExponentialPhi(h, phi1, phi2);
    return TranslateExponential(x, y, u, v, ug, vg, ax, ay, h, phi1, phi2, m, dt);
  }
  TranslationStep s;
  s.u = u + dt * (inv_tau * (ug - u) + ax);
  s.v = v + dt * (inv_tau * (vg - v) + ay);
  s.x = x + dt * u;
  s.y = y + dt * v;
  s.jx = m * ((s.u - u) - ax * dt);
  s.jy = m * ((s.v - v) - ay * dt);
  return s;
}

}  // namespace riser::solver
