// Binary collision of two equal hard spheres moving in the x-y plane and spinning about z:
// Eq. (18)-(26) of the seed paper with the three-parameter hard-sphere model of Walton (normal
// restitution e, Coulomb friction mu_f, tangential restitution beta0), as used by Hoomans et al.
// (1996) and Helland et al. Pure kernels on plain values (docs/architecture.md): no allocation, no
// globals.
//
// Conventions (docs/dsmc.md derives every line):
//  - n is the unit normal from the centre of i to the centre of j at contact; s = z x n = (-n_y,
//  n_x).
//  - The impulse J acts on i, -J on j (Eq. 18-19); the kernels return J / m, i.e. the velocity
//    change of i. Angular momentum about the contact point is conserved: I dw = r (n x J)_z for
//    both spheres (Eq. 20-21 with the radius r = d / 2 that the printed equations lack).
//  - Contact-point relative velocity (Eq. 22): g_c = v_i - v_j + r (w_i + w_j) s. Its normal part
//    g_n = g_c . n > 0 while approaching; its tangential part is the scalar g_t = g_c . s (in the
//    plane the tangent is one-dimensional). Eq. (26) as printed has v x n where v . n is meant.
//  - Normal impulse (Eq. 23): J_n / m = -(1 + e) g_n / 2 (reduced mass m / 2).
//  - Tangential impulse: per unit J_t / m the tangential contact velocity changes by 2 q with
//    q = 1 + m r^2 / I (q = 7/2 for a solid sphere, I = m d^2 / 10; q = 1 without rotation).
//      sticking (|g_t| <= q mu_f (1 + e) g_n / (1 + beta0)): g_t' = -beta0 g_t,
//                                        J_t / m = -(1 + beta0) g_t / (2 q);
//      sliding (otherwise):              J_t / m = -sign(g_t) mu_f (1 + e) g_n / 2 = -mu_f |J_n| /
//      m,
//    which is Eq. (24); Eq. (24) alone is only the sliding branch.
//  - Moment of inertia I = inertia_factor m d^2. The printed Eq. (20) has m d^2 / 4, which is the
//    moment of inertia of a thin ring (m r^2) and dimensionally lacks the lever arm; the paper's
//    own Eq. (17) uses the solid sphere m d^2 / 10, which is the default here.
#pragma once

#include <cmath>

namespace riser::solver {

// Parameters of the three-parameter hard-sphere model for equal spheres.
struct HardSphereModel {
  double e = 1.0;               // normal restitution e_pp [-]
  double mu_f = 0.0;            // Coulomb friction coefficient [-]
  double beta0 = -1.0;          // tangential restitution, -1 (smooth) ... 1 (perfectly rough) [-]
  double radius_m = 0.0;        // sphere radius d / 2 [m]
  double inertia_factor = 0.1;  // I = inertia_factor m d^2; 1/10 for a solid sphere [-]
  bool rotation = true;         // spin enters g_c and is updated; off: translation only
};

enum class ContactRegime { kSeparating, kSticking, kSliding };

// Velocity change of sphere i (J / m) and spin change of both spheres from one collision.
// Sphere j changes by (-du, -dv) and by the same domega (Eq. 21: -n x (-J) = n x J).
struct ImpulseChange {
  double du = 0;      // u_i' - u_i [m/s]
  double dv = 0;      // v_i' - v_i [m/s]
  double domega = 0;  // w_i' - w_i = w_j' - w_j [rad/s]
  ContactRegime regime = ContactRegime::kSeparating;
};

// q = 1 + m r^2 / I of the tangential effective mass; 1 when rotation is off.
inline double TangentialMassFactor(const HardSphereModel& m) {
  return m.rotation ? 1.0 + 1.0 / (4.0 * m.inertia_factor) : 1.0;
}

// Walton's critical ratio g_t / g_n at which the contact passes from sticking to sliding:
// q mu_f (1 + e) / (1 + beta0). Infinite for beta0 = -1 (never slides: no tangential impulse).
inline double StickSlipRatio(const HardSphereModel& m) {
  return TangentialMassFactor(m) * m.mu_f * (1.0 + m.e) / (1.0 + m.beta0);
}

// Eq. (18)-(26) with Walton's sliding/sticking cases: impulse for the collision of i (u_i, v_i,
// w_i) with j (u_j, v_j, w_j) along the unit normal (nx, ny) pointing from i to j.
inline ImpulseChange HardSphereImpulse(const HardSphereModel& m, double nx, double ny, double ui,
                                       double vi, double wi, double uj, double vj, double wj) {
  ImpulseChange out;
  const double gx = ui - uj;
  const double gy = vi - vj;
  const double gn = gx * nx + gy * ny;
  if (!(gn > 0.0)) return out;  // not approaching: no impulse
  const double sx = -ny;
  const double sy = nx;
  double gt = gx * sx + gy * sy;
  if (m.rotation) gt += m.radius_m * (wi + wj);
  const double q = TangentialMassFactor(m);
  const double jn = -0.5 * (1.0 + m.e) * gn;  // J_n / m, Eq. (23)
  const double jt_stick = -(1.0 + m.beta0) * gt / (2.0 * q);
  const double jt_slide_mag = -m.mu_f * jn;  // mu_f |J_n| / m, Eq. (24)
  double jt;
  if (std::fabs(jt_stick) <= jt_slide_mag) {
    jt = jt_stick;
    out.regime = ContactRegime::kSticking;
  } else {
    jt = gt > 0.0 ? -jt_slide_mag : jt_slide_mag;
    out.regime = ContactRegime::kSliding;
  }
  out.du = jn * nx + jt * sx;
  out.dv = jn * ny + jt * sy;
  // I dw = r m (J_t / m) (n x s)_z with (n x s)_z = 1 and I = k m (2 r)^2: dw = J_t / (4 k r).
  if (m.rotation) out.domega = jt / (4.0 * m.inertia_factor * m.radius_m);
  return out;
}

// Collision normal for motion in the plane: the impact parameter b is uniform on [-d, d], so the
// angle a between n and the relative velocity g = v_i - v_j has sin a = b / d uniform on [-1, 1]
// and cos a >= 0: n = cos a g^ + sin a (z x g^). u01 is one uniform draw in (0, 1).
// Returns false (n untouched) when |g| = 0.
inline bool ImpactNormal(double gx, double gy, double u01, double& nx, double& ny) {
  const double g = std::sqrt(gx * gx + gy * gy);
  if (!(g > 0.0)) return false;
  const double ex = gx / g;
  const double ey = gy / g;
  const double sin_a = 2.0 * u01 - 1.0;
  const double cos_a = std::sqrt(std::fmax(0.0, 1.0 - sin_a * sin_a));
  nx = cos_a * ex - sin_a * ey;
  ny = cos_a * ey + sin_a * ex;
  return true;
}

}  // namespace riser::solver
