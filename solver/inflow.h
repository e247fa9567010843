// Parcel inflow at the riser bottom (Sec. 3.6 of the seed paper: uniform bottom inlet).
//
// Deterministic accumulator rather than Poisson sampling: the parcels owed, rate * dt, are added to
// a carry and the integer part is injected, so over any interval T the count is rate * T to within
// one parcel (no shot noise on the solids feed; the randomness that matters, the lateral position,
// comes from CounterRng). The m-th parcel of a step crosses the inlet at t_m = (m - carry0) / rate
// after the step start, and enters at height inlet_velocity * (dt - t_m), so that the parcels of
// one step do not form a layer at y = 0 when rate * dt > 1.
#pragma once

#include <cmath>
#include <cstdint>

namespace riser::solver {

// Parcels owed for a step: adds rate * dt to carry, returns the integer part, keeps the rest.
inline std::uint64_t InflowCount(double& carry, double rate_per_s, double dt) {
  if (!(rate_per_s > 0.0) || !(dt > 0.0)) return 0;
  const double owed = carry + rate_per_s * dt;
  const double n = std::floor(owed);
  carry = owed - n;
  return static_cast<std::uint64_t>(n);
}

// Time [s] the m-th parcel (m = 1, 2, ...) of a step spends inside the domain by the step's end,
// for the carry at the step start. Never negative and never more than dt.
inline double InflowTimeInside(std::uint64_t m, double carry_at_start, double rate_per_s,
                               double dt) {
  const double t_m = (static_cast<double>(m) - carry_at_start) / rate_per_s;
  return std::fmin(std::fmax(dt - t_m, 0.0), dt);
}

}  // namespace riser::solver
