#include "analysis/statistics.h"

#include <array>
#include <cmath>
#include <stdexcept>

namespace riser::analysis {

SampleStats Summarize(std::span<const double> values) {
  SampleStats s;
  double mean = 0.0;
  double m2 = 0.0;
  for (double x : values) {
    ++s.n;
    const double delta = x - mean;
    mean += delta / static_cast<double>(s.n);
    m2 += delta * (x - mean);
  }
  s.mean = mean;
  if (s.n >= 2) {
    s.stddev = std::sqrt(m2 / static_cast<double>(s.n - 1));
    s.ci95_half = StudentT975(s.n - 1) * s.stddev / std::sqrt(static_cast<double>(s.n));
  }
  return s;
}

double StudentT975(std::size_t dof) {
  if (dof == 0) throw std::invalid_argument("StudentT975: degrees of freedom must be >= 1");
  // Exact table for small dof (Abramowitz & Stegun, Table 26.10); beyond it the Cornish-Fisher
  // expansion in 1/dof about the normal quantile 1.959964, accurate to better than 1e-5 at dof
  // > 30.
  static constexpr std::array<double, 30> kTable = {
      12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004,
      2.262157,  2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905,
      2.109816,  2.100922, 2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899,
      2.059539,  2.055529, 2.051831, 2.048407, 2.045230, 2.042272};
  if (dof <= kTable.size()) return kTable[dof - 1];
  const double z = 1.959963984540054;
  const double v = static_cast<double>(dof);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * v * v * v);
}

}  // namespace riser::analysis
