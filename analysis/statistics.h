// Sample statistics for ensembles over seeds: mean, standard deviation, and the two-sided 95%
// confidence interval of the mean from Student's t distribution with n - 1 degrees of freedom.
#pragma once

#include <cstddef>
#include <span>

namespace riser::analysis {

struct SampleStats {
  std::size_t n = 0;
  double mean = 0;
  double stddev = 0;  // sample standard deviation, divisor n - 1 (0 when n < 2)
  double ci95_half =
      0;  // half-width of the 95% CI of the mean, t_{0.975,n-1} s / sqrt(n); 0 if n < 2
  double ci95_low() const { return mean - ci95_half; }
  double ci95_high() const { return mean + ci95_half; }
};

// Mean, standard deviation and 95% CI of the values; n = 0 gives all zeros. Uses Welford's
// one-pass update, which stays accurate when the spread is small against the mean.
SampleStats Summarize(std::span<const double> values);

// Two-sided 95% quantile t_{0.975, dof} of Student's t distribution for dof >= 1.
double StudentT975(std::size_t dof);

}  // namespace riser::analysis
