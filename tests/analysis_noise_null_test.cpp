// The noise null model and the significance tests of AnalyzeSignal (analysis/signal_analysis.h):
// on white noise of several distributions riser must report noise, no wavelet cluster band and no
// dominant frequency (at the stated false-alarm rates); on a signal with real clusters it must
// recover them and say they are not noise.
#include "analysis/noise_null.h"
#include "analysis/signal_analysis.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace riser::analysis {
namespace {

constexpr double kFs = 133.12;       // the paper's sampling rate (Fig. 20: D7 = 0.52-1.04 Hz)
constexpr double kFsFast = 1064.96;  // eight times faster

enum class Noise { kGaussian, kHalfNormal, kPoissonEq29 };

// White noise of n samples. kPoissonEq29: Poisson parcel counts of mean 0.7 (a one-cell probe of
// the demo riser) turned into eps_s by Eq. 29 of a monolayer cell, eps_s = 0.8574 (N a1)^1.5 with
// a1 = 100 real particles x (pi/4) (1e-4 m)^2 / (2 mm x 6.67 mm) the area fraction of one parcel.
std::vector<double> WhiteNoise(Noise kind, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::poisson_distribution<int> counts(0.7);
  const double a1 = 100 * 0.25 * std::numbers::pi * 1e-8 / (0.002 * 0.08 / 12);
  std::vector<double> x(n);
  for (double& v : x) {
    switch (kind) {
      case Noise::kGaussian:
        v = 0.01 + 0.002 * normal(gen);
        break;
      case Noise::kHalfNormal:
        v = 0.002 * std::abs(normal(gen));
        break;
      case Noise::kPoissonEq29:
        v = 0.8573827581049918 * std::pow(counts(gen) * a1, 1.5);
        break;
    }
  }
  return x;
}

TEST(NoiseNull, PermutedCopiesAreReproduciblePermutations) {
  std::vector<double> x(1000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>(i);
  std::vector<double> a, b, c;
  PermutedCopy(x, 7, 3, a);
  PermutedCopy(x, 7, 3, b);
  PermutedCopy(x, 7, 4, c);
  EXPECT_EQ(a, b);  // the same (seed, copy): the same bits
  EXPECT_NE(a, c);
  EXPECT_NE(a, x);
  std::vector<double> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, x);  // the same values, reordered
  // Uniformity: over 4000 copies each value lands in slot 0 with probability 1/1000; the count of
  // value 0 there is Binomial(4000, 1e-3), mean 4, so anything above 16 (6 sd) is a biased draw.
  int zero_first = 0;
  std::vector<double> small = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  std::vector<int> slot_of_zero(10, 0);
  for (std::uint64_t k = 0; k < 4000; ++k) {
    PermutedCopy(x, 11, k, a);
    zero_first += a[0] == 0.0;
    PermutedCopy(small, 11, k, c);
    ++slot_of_zero[std::find(c.begin(), c.end(), 0.0) - c.begin()];
  }
  EXPECT_LE(zero_first, 16);
  // Each of the 10 slots holds value 0 in 400 +- 19 (1 sd) of 4000 copies; 6 sd is 114.
  for (int k = 0; k < 10; ++k) EXPECT_NEAR(slot_of_zero[k], 400, 114) << "slot " << k;
}

TEST(NoiseNull, ScaledChiSquareTailMatchesKnownValues) {
  // chi^2_2 (mean 2, variance 4) has P(X >= x) = exp(-x / 2).
  EXPECT_NEAR(ScaledChiSquareUpperTail(4.6, 2, 4), std::exp(-2.3), 1e-12);
  // 5 chi^2_2: mean 10, variance 100, P(X >= 10 x) = exp(-x).
  EXPECT_NEAR(ScaledChiSquareUpperTail(30, 10, 100), std::exp(-3.0), 1e-12);
  // chi^2_10 upper 1% point is 23.209 (tables).
  EXPECT_NEAR(ScaledChiSquareUpperTail(23.209, 10, 20), 0.01, 2e-5);
  EXPECT_EQ(ScaledChiSquareUpperTail(1, 0, 0), 0.0);
  EXPECT_EQ(ScaledChiSquareUpperTail(0, 0, 0), 1.0);
}

TEST(NoiseNull, WhiteNoiseLevelEnergyIsVarianceTimesCoefficientShare) {
  // Orthonormal periodized db4 with N = 4096 = 2^12: each detail coefficient of white noise of
  // variance s^2 has variance s^2, level j has n_j = N / 2^j of them, so the level energy
  // sum_k d_jk^2 / N has mean s^2 / 2^j. The permuted copies of one Gaussian record must give it
  // within 3 standard errors of their mean (sd / sqrt(200)).
  const auto x = WhiteNoise(Noise::kGaussian, 4096, 5);
  const SignalAnalysis a = AnalyzeSignal(x, kFs);
  const double var = a.clusters.stddev * a.clusters.stddev * (4095.0 / 4096.0);  // divisor N
  ASSERT_EQ(a.wavelet.levels.size(), 7u);
  for (const LevelTest& t : a.wavelet.levels) {
    const double expected = var / std::ldexp(1.0, t.level);
    EXPECT_NEAR(t.white_noise_variance, expected, 3 * t.null_sd / std::sqrt(200.0) + 1e-15)
        << "D" << t.level;
  }
}

// Counts, over `signals` records of one kind of white noise at one rate, how often each test
// calls the noise structured. Each test runs at a family-wise false-alarm rate of about 1%
// (cluster frequency: 3 sd, 0.13% one-sided; band: Bonferroni over the levels at 1%; peak: Sidak
// over the bins at 1%), so among 20 records more than 2 alarms of one kind has probability
// 1 - sum_{k<=2} Binomial(20, 0.01) = 0.1%.
void ExpectNoiseIsReportedAsNoise(Noise kind, double fs, std::size_t n, int signals) {
  int structured = 0, bands = 0, welch_peaks = 0, periodogram_peaks = 0;
  for (int k = 0; k < signals; ++k) {
    const auto x = WhiteNoise(kind, n, 1000 + static_cast<std::uint64_t>(k));
    const SignalAnalysis a = AnalyzeSignal(x, fs);
    structured += !a.verdict.noise_dominated;
    bands += a.wavelet.cluster_level != 0;
    welch_peaks += a.welch.significant;
    periodogram_peaks += a.periodogram.significant;
    if (k == 0) {
      // Soong's statistics of noise are not zero (white noise crosses mean + 2 sigma about
      // N p (1 - p) times, p the fraction above): the null reproduces them.
      EXPECT_GT(a.clusters.count, 0u);
      EXPECT_NEAR(a.clusters.time_fraction, a.null.time_fraction.mean,
                  3 * a.null.time_fraction.sd + 1e-12);
      EXPECT_FALSE(a.verdict.reason.empty());
      EXPECT_FALSE(a.welch.dominant_hz().has_value() && a.periodogram.dominant_hz().has_value());
    }
  }
  const int limit = signals >= 20 ? 2 : 1;
  EXPECT_LE(structured, limit);
  EXPECT_LE(bands, limit);
  EXPECT_LE(welch_peaks, limit);
  EXPECT_LE(periodogram_peaks, limit);
}

TEST(NoiseNull, GaussianWhiteNoiseHasNoClustersBandOrDominantFrequency) {
  // 10 s records, the validation's statistics window.
  ExpectNoiseIsReportedAsNoise(Noise::kGaussian, kFs, 1331, 20);
  ExpectNoiseIsReportedAsNoise(Noise::kGaussian, kFsFast, 10650, 10);
}

TEST(NoiseNull, HalfNormalWhiteNoiseHasNoClustersBandOrDominantFrequency) {
  ExpectNoiseIsReportedAsNoise(Noise::kHalfNormal, kFs, 1331, 20);
  ExpectNoiseIsReportedAsNoise(Noise::kHalfNormal, kFsFast, 10650, 10);
}

TEST(NoiseNull, PoissonParcelCountsThroughEq29HaveNoClustersBandOrDominantFrequency) {
  ExpectNoiseIsReportedAsNoise(Noise::kPoissonEq29, kFs, 1331, 20);
  ExpectNoiseIsReportedAsNoise(Noise::kPoissonEq29, kFsFast, 10650, 10);
}

// A two-state signal: clusters of known duration and concentration arrive as a Poisson process
// (exponential gaps after a dead time, so that no two overlap) on a dilute background with small
// Gaussian noise. Returns the truth.
struct TwoState {
  std::vector<double> x;
  std::size_t clusters = 0;
  double total_s = 0;  // total cluster time
  double eps_in = 0;   // concentration inside
};

TwoState MakeTwoState(double fs, double seconds, double rate_hz, double duration_s,
                      std::uint64_t seed) {
  // Background 0.005 + N(0, 0.0005); clusters at 0.08 + N(0, 0.0005). Cluster time fraction
  // F = rate x duration = 0.06 here; Soong's threshold mean + 2 sigma then sits at
  // b + (F + 2 sqrt(F (1 - F))) (c - b) = b + 0.54 (c - b), near the middle of the step, so the
  // interpolated crossings are unbiased (a threshold at fraction phi of a step biases a duration
  // by (1 - 2 phi) / fs).
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::exponential_distribution<double> gap(rate_hz);
  TwoState s;
  const auto n = static_cast<std::size_t>(fs * seconds);
  s.x.resize(n);
  for (double& v : s.x) v = 0.005 + noise(gen);
  s.eps_in = 0.08;
  double t = 1.0;
  const double dead = 0.02;
  // Arrivals: gaps of dead + Exp(rate') with rate' chosen so that the mean spacing is 1 / rate.
  std::exponential_distribution<double> rest(1.0 / (1.0 / rate_hz - duration_s - dead));
  while (true) {
    t += duration_s + dead + rest(gen);
    const double end = t + duration_s;
    if (end > seconds - 1.0) break;
    const auto i0 = static_cast<std::size_t>(std::ceil(t * fs));
    const auto i1 = static_cast<std::size_t>(std::ceil(end * fs));
    for (std::size_t i = i0; i < i1; ++i) s.x[i] = s.eps_in + noise(gen);
    ++s.clusters;
    s.total_s += duration_s;
    t = end;
  }
  (void)gap;
  return s;
}

TEST(NoiseNull, TwoStateClustersAreRecoveredWithinFivePercentAndAreNotNoise) {
  // 2 clusters per second of 30 ms at 1064.96 Hz (32 samples each), 200 s: about 400 clusters.
  const TwoState s = MakeTwoState(kFsFast, 200.0, 2.0, 0.03, 17);
  ASSERT_GT(s.clusters, 300u);
  SignalAnalysisOptions o;
  o.mra.levels = 9;  // D9 = [1.04, 2.08] Hz, A9 below 1.04 Hz
  const SignalAnalysis a = AnalyzeSignal(s.x, kFsFast, o);
  const double T = static_cast<double>(s.x.size()) / kFsFast;
  const double f_true = static_cast<double>(s.clusters) / T;
  EXPECT_NEAR(a.clusters.frequency_hz, f_true, 0.05 * f_true);
  EXPECT_NEAR(a.clusters.time_fraction, s.total_s / T, 0.05 * s.total_s / T);
  EXPECT_NEAR(a.clusters.mean_duration_s, 0.03, 0.05 * 0.03);
  EXPECT_NEAR(a.clusters.mean_eps_s_in_cluster, s.eps_in, 0.05 * s.eps_in);
  EXPECT_FALSE(a.verdict.noise_dominated) << a.verdict.reason;
  EXPECT_TRUE(a.verdict.temporal_structure);
  EXPECT_LT(a.null.frequency_z, -3);
  // The permuted copies keep the time fraction but chop the clusters into single samples.
  EXPECT_NEAR(a.null.time_fraction.mean, a.clusters.time_fraction, 0.05 * a.clusters.time_fraction);
  EXPECT_LT(a.null.mean_duration_s.mean, 2.0 / kFsFast);
  // The significant levels' band holds the cluster frequency.
  ASSERT_GT(a.wavelet.cluster_level, 0);
  EXPECT_LE(a.wavelet.significant_band.low_hz, f_true);
  EXPECT_GE(a.wavelet.significant_band.high_hz, f_true);
}

TEST(NoiseNull, ACountingFloorAboveHalfTheVarianceMakesTheSignalNoise) {
  // The same clusters, told by the caller that independent parcels would give 1 / 1.5 of the
  // variance (dispersion index 1.5 < 2): noise-dominated, for that reason, despite the structure.
  const TwoState s = MakeTwoState(kFs, 200.0, 2.0, 0.06, 23);
  SignalAnalysisOptions o;
  o.dispersion_index = 1.5;
  const SignalAnalysis a = AnalyzeSignal(s.x, kFs, o);
  EXPECT_TRUE(a.verdict.temporal_structure);
  EXPECT_TRUE(a.verdict.counting_noise);
  EXPECT_TRUE(a.verdict.noise_dominated);
  EXPECT_NE(a.verdict.reason.find("counting noise"), std::string::npos) << a.verdict.reason;
  o.dispersion_index = 25;
  EXPECT_FALSE(AnalyzeSignal(s.x, kFs, o).verdict.noise_dominated);
}

TEST(NoiseNull, ASineHasASignificantDominantFrequencyAtItsFrequency) {
  // 3 Hz sine with noise of a tenth of its amplitude, 20 s at 133.12 Hz: the Welch peak lies
  // within one bin of 3 Hz and is significant; so is the periodogram's.
  std::mt19937_64 gen(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> x(2662);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = std::sin(2 * std::numbers::pi * 3.0 * static_cast<double>(i) / kFs) + noise(gen);
  const SignalAnalysis a = AnalyzeSignal(x, kFs);
  ASSERT_TRUE(a.welch.dominant_hz().has_value());
  EXPECT_NEAR(*a.welch.dominant_hz(), 3.0, a.welch.spectrum.resolution_hz);
  ASSERT_TRUE(a.periodogram.dominant_hz().has_value());
  EXPECT_NEAR(*a.periodogram.dominant_hz(), 3.0, a.periodogram.spectrum.resolution_hz);
  EXPECT_LT(a.welch.p_value, 1e-6);
}

TEST(NoiseNull, AnalysisIsReproducibleAndRecordsItsSeed) {
  const auto x = WhiteNoise(Noise::kGaussian, 1331, 9);
  SignalAnalysisOptions o;
  o.null_seed = 12345;
  const SignalAnalysis a = AnalyzeSignal(x, kFs, o);
  const SignalAnalysis b = AnalyzeSignal(x, kFs, o);
  EXPECT_EQ(a.null.seed, 12345u);
  EXPECT_EQ(a.null.permutations, 200u);
  EXPECT_EQ(a.null.frequency_hz.mean, b.null.frequency_hz.mean);
  EXPECT_EQ(a.null.frequency_hz.sd, b.null.frequency_hz.sd);
  EXPECT_EQ(a.welch.p_value, b.welch.p_value);
  o.null_seed = 54321;
  EXPECT_NE(AnalyzeSignal(x, kFs, o).null.frequency_hz.mean, a.null.frequency_hz.mean);
}

TEST(NoiseNull, WithoutCopiesNothingIsSignificantAndEverythingIsNoise) {
  // --permutations 0 turns the null model off: no spread to test against, so no dominant
  // frequency, no band, and no claim of temporal structure.
  std::vector<double> x(2662);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = std::sin(2 * std::numbers::pi * 3.0 * static_cast<double>(i) / kFs);
  SignalAnalysisOptions o;
  o.null_permutations = 0;
  const SignalAnalysis a = AnalyzeSignal(x, kFs, o);
  EXPECT_FALSE(a.welch.significant);
  EXPECT_FALSE(a.periodogram.significant);
  EXPECT_EQ(a.wavelet.cluster_level, 0);
  EXPECT_TRUE(a.verdict.noise_dominated);
  EXPECT_EQ(a.null.permutations, 0u);
}

}  // namespace
}  // namespace riser::analysis
