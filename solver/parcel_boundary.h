// Periodic wrap of parcel positions (the periodic box scene; ParcelBoundary::kPeriodic). A plain
// kernel, so that other drivers (e.g. the DSMC box scene) can reuse it.
#pragma once

#include <cmath>

namespace riser::solver {

// Wraps s [m] into [0, period); a value that rounds onto the period maps to 0. A NaN or an infinity
// is returned unchanged, so that the caller's divergence check still sees it.
inline double WrapPeriodic(double s, double period) {
  if (s >= 0.0 && s < period) return s;
  if (!std::isfinite(s)) return s;
  double r = s - period * std::floor(s / period);
  if (r >= period || r < 0.0) r = 0.0;
  return r;
}

}  // namespace riser::solver
