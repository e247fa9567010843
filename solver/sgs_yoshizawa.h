// Subgrid-scale eddy viscosity for the gas LES, Eq. (11) of the seed paper with Yoshizawa's
// local-equilibrium closure for the subgrid kinetic energy.
//
// Eq. (11): mu_t = C_v Delta rho_g k_sgs^(1/2), Delta = (dx dy)^(1/2).
// The paper takes k_sgs from Yuu et al.'s model, which is garbled in print (its k_g = u'_x u'_y / 2
// is not even positive definite). We close k_sgs instead with the one-equation model of Yoshizawa
// & Horiuti (J. Phys. Soc. Jpn. 54 (1985) 2834) in local equilibrium (production = dissipation):
//   mu_t |S|^2 / rho = C_eps k^(3/2) / Delta   with   mu_t = C_v Delta rho k^(1/2)
//   =>  k_sgs = (C_v / C_eps) Delta^2 |S|^2,  |S| = (2 S_ij S_ij)^(1/2),
//   =>  mu_t  = C_v^(3/2) C_eps^(-1/2) rho Delta^2 |S|,
// a Smagorinsky model with C_s^2 = C_v^1.5 / C_eps^0.5.
// Constants of Yoshizawa & Horiuti: C_v = 0.05, C_eps = 1.0 (C_s = 0.106). OpenFOAM's kEqn /
// Smagorinsky use the same form with C_k = 0.094, C_e = 1.048 (C_s = 0.168).
#pragma once

#include <cmath>

namespace riser::solver {

inline constexpr double kYoshizawaCv = 0.05;   // C_v of Yoshizawa & Horiuti (1985) [-]
inline constexpr double kYoshizawaCeps = 1.0;  // C_eps of Yoshizawa & Horiuti (1985) [-]

// LES filter width of Eq. (11): Delta = (dx dy)^(1/2) [m].
inline double LesFilterWidth(double dx, double dy) { return std::sqrt(dx * dy); }

// Yoshizawa's local-equilibrium subgrid energy k_sgs = (C_v / C_eps) Delta^2 |S|^2 [m^2/s^2].
inline double YoshizawaSgsEnergy(double delta, double strain_rate, double c_v, double c_eps) {
  return (c_v / c_eps) * delta * delta * strain_rate * strain_rate;
}

// Eq. (11): mu_t = C_v Delta rho_g k_sgs^(1/2) [Pa s] with k_sgs from YoshizawaSgsEnergy;
// strain_rate is |S| = (2 S_ij S_ij)^(1/2) [1/s].
inline double YoshizawaEddyViscosity(double rho_g, double delta, double strain_rate, double c_v,
                                     double c_eps) {
  return c_v * delta * rho_g * std::sqrt(YoshizawaSgsEnergy(delta, strain_rate, c_v, c_eps));
}

}  // namespace riser::solver
