// The noise null model of a probe signal (docs/analysis.md, "Noise null model"): copies of the
// signal with its own samples in random order. A permuted copy keeps the signal's exact
// distribution of values (its mean, sigma and Soong threshold, its skewness, its counting
// statistics) and destroys only the order, so whatever a statistic of the signal shares with the
// statistic of its copies is not evidence of temporal structure: clusters are runs of high
// samples, and white noise of the same values has runs too.
//
// The copies are reproducible: copy c of a signal is the Fisher-Yates shuffle driven by Random123's
// Philox4x64-10 keyed by (seed, "perm") with the counter (c, block), so the same seed gives the
// same copies on any machine and thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace riser::analysis {

// The seed of the permutations unless the caller picks one ("null" in ASCII); recorded with every
// result so the null can be recomputed.
inline constexpr std::uint64_t kDefaultNullSeed = 0x6e756c6cULL;

// Writes copy `copy` of x, permuted, into out (resized to x.size()).
void PermutedCopy(std::span<const double> x, std::uint64_t seed, std::uint64_t copy,
                  std::vector<double>& out);

// Mean and sample standard deviation (divisor n - 1) of a statistic over the copies that define
// it (n of them).
struct NullSpread {
  std::size_t n = 0;
  double mean = 0;
  double sd = 0;
};
NullSpread SpreadOf(std::span<const double> values);

// Upper-tail probability P(X >= x) of a scaled chi-square variable X = s chi^2_nu whose mean and
// variance are the given ones (Satterthwaite: s = var / (2 mean), nu = 2 mean^2 / var). A sum of
// squared (nearly) Gaussian terms, such as one wavelet level's energy or one PSD bin of white
// noise, follows it; fitting mean and variance from the permuted copies carries the signal's own
// kurtosis into the degrees of freedom. Degenerate spreads (var <= 0 or mean <= 0): 1 for x <=
// mean, else 0.
double ScaledChiSquareUpperTail(double x, double mean, double var);

}  // namespace riser::analysis
