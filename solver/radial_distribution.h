// Radial distribution function at contact, Eq. (3) of the seed paper (Ogawa et al., after [33]):
//   g0(eps_s) = [1 - (eps_s / eps_s_max)^(1/3)]^(-1),  eps_s_max = 0.63 in the paper.
#pragma once

#include <cmath>

namespace riser::solver {

// Eq. (3). Defined for 0 <= eps_s < eps_s_max; callers bound eps_s below packing first.
inline double RadialDistributionG0(double eps_s, double eps_s_max) {
  return 1.0 / (1.0 - std::cbrt(eps_s / eps_s_max));
}

}  // namespace riser::solver
