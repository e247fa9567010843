// The noise verdict the `metrics` and `ensemble` tables show beside each probe's rows.
#pragma once

#include <string>

namespace riser::client {

// The per-probe metric a worker uploads for each run: 1 when the probe's cluster statistics are
// not distinguishable from its noise null model (counting noise), 0 when they are. Its ensemble
// mean is the fraction of the seeds flagged.
inline constexpr const char* kNoiseMetric = "noise_dominated";

// Whether a --metric filter leaves the noise_dominated rows out of the answer.
inline bool FilterDropsNoise(const std::string& metric) {
  return !metric.empty() && metric != kNoiseMetric;
}

}  // namespace riser::client
