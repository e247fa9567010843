#include "analysis/noise_null.h"

#include <Random123/philox.h>

#include <boost/math/special_functions/gamma.hpp>
#include <cmath>

namespace riser::analysis {
namespace {
__extension__ typedef unsigned __int128 Uint128;  // GCC's 128-bit integer (not ISO C++)
}  // namespace

void PermutedCopy(std::span<const double> x, std::uint64_t seed, std::uint64_t copy,
                  std::vector<double>& out) {
  out.assign(x.begin(), x.end());
  const std::size_t n = out.size();
  if (n < 2) return;
  r123::Philox4x64 philox;
  const r123::Philox4x64::key_type key = {{seed, 0x7065726dULL}};  // "perm"
  r123::Philox4x64::ctr_type ctr = {{copy, 0, 0, 0}};
  r123::Philox4x64::ctr_type words = philox(ctr, key);
  int used = 0;
  // Fisher-Yates from the top: slot i swaps with a uniform j in [0, i]. j = floor(w (i + 1) /
  // 2^64) of a 64-bit word w; its bias, at most (i + 1) / 2^64, is far below anything a record
  // length can show.
  for (std::size_t i = n - 1; i > 0; --i) {
    if (used == 4) {
      ++ctr.v[1];
      words = philox(ctr, key);
      used = 0;
    }
    const Uint128 wide = static_cast<Uint128>(words.v[used++]) * static_cast<Uint128>(i + 1);
    const auto j = static_cast<std::size_t>(wide >> 64);
    std::swap(out[i], out[j]);
  }
}

NullSpread SpreadOf(std::span<const double> values) {
  NullSpread s;
  s.n = values.size();
  if (s.n == 0) return s;
  double sum = 0;
  for (const double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n < 2) return s;
  double ss = 0;
  for (const double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(s.n - 1));
  return s;
}

double ScaledChiSquareUpperTail(double x, double mean, double var) {
  if (!(var > 0) || !(mean > 0)) return x <= mean ? 1.0 : 0.0;
  const double scale = var / (2.0 * mean);
  const double nu = 2.0 * mean * mean / var;
  if (x <= 0) return 1.0;
  // P(s chi^2_nu >= x) = Q(nu / 2, x / (2 s)), the regularised upper incomplete gamma function.
  return boost::math::gamma_q(0.5 * nu, 0.5 * x / scale);
}

}  // namespace riser::analysis
