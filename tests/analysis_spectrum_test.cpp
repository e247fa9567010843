// Welch power spectral density: peak position, Parseval, white-noise level and flatness, threads.
#include "analysis/spectrum.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

namespace riser::analysis {
namespace {

constexpr double kPi = std::numbers::pi;

// Gaussian white noise by Box-Muller from mt19937_64, whose output sequence the standard fixes,
// so the samples are the same on every platform.
std::vector<double> WhiteNoise(std::size_t n, double sd, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  auto uniform = [&] { return (static_cast<double>(gen() >> 11) + 0.5) * 0x1.0p-53; };
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; i += 2) {
    const double r = std::sqrt(-2 * std::log(uniform())), a = 2 * kPi * uniform();
    x[i] = sd * r * std::cos(a);
    if (i + 1 < n) x[i + 1] = sd * r * std::sin(a);
  }
  return x;
}

double Variance(const std::vector<double>& x) {
  double m = 0;
  for (double v : x) m += v;
  m /= static_cast<double>(x.size());
  double s = 0;
  for (double v : x) s += (v - m) * (v - m);
  return s / static_cast<double>(x.size() - 1);
}

double Integral(const Spectrum& sp) {
  double s = 0;
  for (double p : sp.psd) s += p;
  return s * sp.resolution_hz;
}

TEST(AnalysisSpectrum, SinePeakLiesWithinOneBinOfItsFrequency) {
  // 0.1 + 0.02 sin(2 pi 3.37 t) + noise of sd 0.005, fs = 100 Hz, 100 s. The DC offset is removed
  // and excluded; the largest bin must be within df of 3.37 Hz, for the default segment
  // (2 floor(10000 / 9) = 2222 samples, df = 0.045 Hz) and for 512 samples (df = 0.195 Hz).
  const double fs = 100, f0 = 3.37;
  auto x = WhiteNoise(10000, 0.005, 7);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] += 0.1 + 0.02 * std::sin(2 * kPi * f0 * static_cast<double>(i) / fs);
  const Spectrum def = WelchPsd(x, fs);
  EXPECT_EQ(def.segment_length, 2222u);
  EXPECT_EQ(def.segments, 8u);  // hop 1111: starts 0, 1111, ..., 7777; 7777 + 2222 <= 10000
  EXPECT_NEAR(def.resolution_hz, fs / 2222, 1e-15);
  EXPECT_LE(std::abs(def.dominant_hz - f0), def.resolution_hz) << def.dominant_hz;
  const Spectrum s512 = WelchPsd(x, fs, {.segment_length = 512});
  EXPECT_LE(std::abs(s512.dominant_hz - f0), s512.resolution_hz) << s512.dominant_hz;
  EXPECT_EQ(s512.freq_hz.size(), 257u);
  EXPECT_DOUBLE_EQ(s512.freq_hz.back(), 50.0);
}

TEST(AnalysisSpectrum, IntegralEqualsWindowWeightedVarianceExactly) {
  // One segment (L = N): discrete Parseval gives sum(psd) df = sum (w (x - mean))^2 / sum w^2
  // exactly, for even and odd L (the Nyquist bin exists only for even L).
  for (std::size_t n : {1000u, 999u}) {
    const auto x = WhiteNoise(n, 1.0, 11);
    double mean = 0;
    for (double v : x) mean += v;
    mean /= static_cast<double>(n);
    double num = 0, den = 0;
    for (std::size_t m = 0; m < n; ++m) {
      const double s = std::sin(kPi * static_cast<double>(m) / static_cast<double>(n));
      num += std::pow(s * s * (x[m] - mean), 2);
      den += std::pow(s * s, 2);
    }
    const Spectrum sp = WelchPsd(x, 50.0, {.segment_length = n});
    EXPECT_EQ(sp.segments, 1u);
    EXPECT_NEAR(Integral(sp), num / den, 1e-12 * num / den) << "N = " << n;
  }
}

TEST(AnalysisSpectrum, IntegralEqualsVarianceParseval) {
  // Sine of amplitude 0.5 (variance 0.125) plus white noise of sd 0.2 (variance 0.04), fs = 64 Hz,
  // 2^16 samples, default segment (2 floor(65536 / 9) = 14562 samples, 8 segments). The Welch
  // integral is an estimate of the variance; it must agree with the record's sample variance within
  // 2% (the window-weighted variance of 8 half-overlapping segments differs from the plain one by
  // far less: the sine has ~1700 periods per segment, the noise's relative scatter is ~1%).
  auto x = WhiteNoise(1 << 16, 0.2, 3);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] += 0.5 * std::sin(2 * kPi * 7.3 * static_cast<double>(i) / 64.0);
  const Spectrum sp = WelchPsd(x, 64.0);
  EXPECT_EQ(sp.segment_length, 14562u);
  EXPECT_EQ(sp.segments, 8u);
  const double var = Variance(x);
  EXPECT_NEAR(var, 0.165, 0.165 * 0.02);
  EXPECT_NEAR(Integral(sp), var, 0.02 * var);
}

TEST(AnalysisSpectrum, WhiteNoiseIsFlatAtTwiceVarianceOverRate) {
  // White noise of variance s^2 has the one-sided density 2 s^2 / fs. 2^18 samples, L = 256:
  // 2047 half-overlapping Hann segments; a Welch bin then has relative standard deviation
  // sqrt((1 + 2 * 0.167^2) / 2047) = 0.023 (0.167 = Hann overlap correlation at 50%). Bins 2..127
  // must lie within 12% (5 standard deviations) of 2 s^2 / fs, and their mean within 2%.
  // The segment mean is removed before windowing, which takes the projection on the constant out
  // of the lowest bins: with w_m = sin^2(pi m / L), W_0 = L/2, W_1 = -L/4, sum w^2 = 3L/8,
  // E|X_k|^2 / s^2 = sum w^2 - 2|W_k|^2 / L + |W_k|^2 / L = 3L/8 - |W_k|^2 / L, i.e. L/8 at DC
  // (1/3 of the flat value, and not doubled: level/6) and 5L/16 at bin 1 (5/6 of the level).
  const double fs = 1000, sd = 0.01;
  const auto x = WhiteNoise(1 << 18, sd, 5);
  const Spectrum sp = WelchPsd(x, fs, {.segment_length = 256});
  EXPECT_EQ(sp.segments, 2047u);
  const double level = 2 * sd * sd / fs;
  double mean = 0;
  for (std::size_t k = 2; k < 128; ++k) {
    EXPECT_NEAR(sp.psd[k], level, 0.12 * level) << "bin " << k;
    mean += sp.psd[k] / 126;
  }
  EXPECT_NEAR(mean, level, 0.02 * level);
  EXPECT_NEAR(sp.psd[1], 5.0 / 6 * level, 0.12 * 5.0 / 6 * level);
  EXPECT_NEAR(sp.psd[0], level / 6, 0.17 * level / 6);  // chi^2_1 per segment: sqrt(2) wider
}

TEST(AnalysisSpectrum, ConcurrentCallsGiveTheSameBitsAsSerialOnes) {
  // Plans are created under a mutex and executed on private buffers: four threads computing
  // spectra of different lengths at once must reproduce the serial results bit for bit.
  std::vector<std::vector<double>> signals;
  std::vector<Spectrum> serial;
  for (int t = 0; t < 4; ++t) {
    signals.push_back(WhiteNoise(3000 + 500 * static_cast<std::size_t>(t), 1.0, 20 + t));
    serial.push_back(WelchPsd(signals.back(), 10.0, {.segment_length = 100u + 37u * t}));
  }
  std::vector<Spectrum> parallel(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int rep = 0; rep < 20; ++rep)
        parallel[t] = WelchPsd(signals[t], 10.0, {.segment_length = 100u + 37u * t});
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(parallel[t].psd, serial[t].psd) << "thread " << t;
}

TEST(AnalysisSpectrum, RejectsTooShortSignalsAndBadRates) {
  const std::vector<double> one = {1.0};
  const std::vector<double> two = {1.0, 2.0};
  EXPECT_THROW(WelchPsd(one, 10.0), std::invalid_argument);
  EXPECT_THROW(WelchPsd(two, -1.0), std::invalid_argument);
  EXPECT_EQ(WelchPsd(two, 10.0).segment_length, 2u);  // below 16 samples: one periodogram
}

}  // namespace
}  // namespace riser::analysis
