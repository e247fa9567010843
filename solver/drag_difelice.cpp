#include "solver/drag_difelice.h"

#include <numbers>

namespace riser::solver {

double TerminalVelocity(double rho_s, double rho_g, double d, double mu, double gravity) {
  const double net_weight = std::numbers::pi / 6.0 * d * d * d * (rho_s - rho_g) * gravity;
  const double a = std::sqrt(8.0 * net_weight / (std::numbers::pi * d * d * rho_g));
  const double b = 4.8 * std::sqrt(mu / (rho_g * d));
  constexpr double c = 0.63;
  // Positive root of c s^2 + b s - a = 0, written to avoid cancellation when b^2 >> 4 a c.
  const double s = 2.0 * a / (b + std::sqrt(b * b + 4.0 * c * a));
  return s * s;
}

}  // namespace riser::solver
