// Parcel-wall rebound at the side walls x = 0 and x = W, Eq. (30)-(31) of the seed paper.
//
// Eq. (30) as implemented: the normal velocity reverses and is scaled by e_n, the tangential
// velocity keeps its direction and is scaled by e_t (u_n' = -e_n u_n, u_t' = e_t u_t). The printed
// Eq. (30) also puts a minus sign on the tangential component; Jun & Tabakoff's coefficients are
// ratios of rebound to impact velocity components in the wall frame (e_t = V_t2 / V_t1 > 0), and a
// reversal of the sliding direction at every impact would be unphysical, so that sign is dropped.
// Eq. (31): e_n and e_t are cubics in the impact angle beta [rad], measured from the wall surface
// (beta = 0 grazing, pi/2 head-on): beta = atan2(|u_n|, |u_t|).
#pragma once

#include <cmath>

#include "solver/case_params.h"

namespace riser::solver {

struct RestitutionPair {
  double e_n = 1;  // normal restitution [-]
  double e_t = 1;  // tangential restitution [-]
};

// Eq. (31): Jun & Tabakoff restitution coefficients at impact angle beta [rad] from the wall.
inline RestitutionPair ImpactAngleRestitution(double beta) {
  const double b2 = beta * beta;
  const double b3 = b2 * beta;
  return {1.0 - 0.4159 * beta + 0.4994 * b2 - 0.292 * b3,
          1.0 - 2.12 * beta + 3.0775 * b2 - 1.1 * b3};
}

// Impact angle [rad] between the velocity and the wall surface, in [0, pi/2].
inline double ImpactAngle(double u_normal, double u_tangential) {
  return std::atan2(std::abs(u_normal), std::abs(u_tangential));
}

// The wall law of the case: constant (e_pw, e_pw_t) or Eq. (31).
struct WallLaw {
  WallRestitution kind = WallRestitution::kImpactAngle;
  double e_n = 1;  // constant law: normal restitution e_pw [-]
  double e_t = 1;  // constant law: tangential restitution e_pw_t [-]

  RestitutionPair At(double u_normal, double u_tangential) const {
    if (kind == WallRestitution::kConstant) return {e_n, e_t};
    return ImpactAngleRestitution(ImpactAngle(u_normal, u_tangential));
  }
};

// Reflection budget per step before the fold of ReflectAtSideWalls takes over.
inline constexpr int kMaxWallReflectionsPerStep = 64;

// Eq. (30) at the side walls: reflects a parcel that ended the step at x outside [0, width] back
// inside, applying the wall law at each impact, and repeats until it is inside (a fast parcel at a
// large dt may cross the channel several times). The overshoot beyond a wall is scaled by e_n, as
// the post-impact normal speed is. After kMaxWallReflectionsPerStep impacts (only reachable with
// e_n close to 1 and an overshoot of many widths) the position is folded into [0, width] by the
// elastic mirror image, so that no parcel ever ends a step outside. Returns the number of impacts
// (0: untouched). A non-finite x is left as it is for the caller's divergence check.
inline int ReflectAtSideWalls(double& x, double& u, double& v, double width, const WallLaw& law) {
  int impacts = 0;
  while ((x < 0.0 || x > width) && impacts < kMaxWallReflectionsPerStep) {
    const RestitutionPair e = law.At(u, v);
    x = x < 0.0 ? -e.e_n * x : width - e.e_n * (x - width);
    u = -e.e_n * u;
    v = e.e_t * v;
    ++impacts;
  }
  if (x < 0.0 || x > width) {
    const double period = 2.0 * width;
    double r = x - period * std::floor(x / period);
    if (r > width) {
      r = period - r;
      u = -u;
    }
    x = std::fmin(std::fmax(r, 0.0), width);
  }
  return impacts;
}

}  // namespace riser::solver
