// Daubechies DWT and multi-resolution analysis: filters, agreement with PyWavelets, perfect
// reconstruction, bands, and the cluster frequency of a synthetic pulse train.
#include "analysis/signal_analysis.h"
#include "analysis/wavelet.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace riser::analysis {
namespace {

constexpr double kPi = std::numbers::pi;

const WaveletMode kAllModes[] = {WaveletMode::kPeriodization, WaveletMode::kSymmetric,
                                 WaveletMode::kZero,          WaveletMode::kConstant,
                                 WaveletMode::kPeriodic,      WaveletMode::kReflect};

// A test signal with something in every band: a slow sine, a fast sine, pulses and noise.
std::vector<double> TestSignal(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    const double u = static_cast<double>(gen() >> 11) * 0x1.0p-53 - 0.5;
    x[i] = 0.05 + 0.02 * std::sin(2 * kPi * t / 211.0) + 0.01 * std::sin(2 * kPi * t / 7.3) +
           0.03 * std::exp(-0.5 * std::pow((static_cast<double>(i % 150) - 75) / 6, 2)) + 0.01 * u;
  }
  return x;
}

struct RefCase {
  std::string wavelet;
  WaveletMode mode;
  int levels;
  std::vector<double> x;
  std::vector<std::vector<double>> coef;  // pywt.wavedec: cA_L, cD_L, ..., cD_1
  std::vector<std::vector<double>> mra;   // waverec of coefficient i alone, trimmed to N
};

// Runs tests/analysis_pywt_reference.py once for all cases. A missing interpreter or PyWavelets
// makes the script fail, and the test with it: the comparison is never skipped.
void RunPywt(std::vector<RefCase>& cases) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("riser_pywt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto in_path = dir / "cases.txt", out_path = dir / "results.txt";
  {
    std::ofstream in(in_path);
    in.precision(17);
    for (const RefCase& c : cases) {
      in << "case " << c.wavelet << " " << WaveletModeName(c.mode) << " " << c.levels << " "
         << c.x.size() << "\n";
      for (double v : c.x) in << v << " ";
      in << "\n";
    }
  }
  const char* env = std::getenv("RISER_PYTHON");
  const std::string python = env ? env : "/usr/bin/python3";
  const std::string cmd = python + " '" + RISER_SOURCE_DIR +
                          "/tests/analysis_pywt_reference.py' '" + in_path.string() + "' '" +
                          out_path.string() + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) std::filesystem::remove_all(dir);
  ASSERT_EQ(rc, 0) << "the PyWavelets reference failed (needs " << python
                   << " with numpy and pywt): " << cmd;
  std::ifstream out(out_path);
  std::string line;
  RefCase* cur = nullptr;
  while (std::getline(out, line)) {
    std::istringstream ss(line);
    std::string tag;
    std::size_t k = 0;
    ss >> tag >> k;
    if (tag == "case") {
      ASSERT_LT(k, cases.size());
      cur = &cases[k];
      continue;
    }
    ASSERT_NE(cur, nullptr);
    std::vector<double> v;
    double d = 0;
    while (ss >> d) v.push_back(d);
    (tag == "coef" ? cur->coef : cur->mra).push_back(std::move(v));
  }
  std::filesystem::remove_all(dir);
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST(AnalysisWavelet, FiltersAreOrthonormalWithVanishingMoments) {
  // dbN's scaling filter h (length 2N) satisfies sum h = sqrt(2), sum h_k h_{k+2m} = delta_m0
  // (orthonormal translates), and its wavelet filter g_k = (-1)^k h_{F-1-k} has N vanishing
  // moments: sum g_k k^p = 0 for p < N, checked relative to sum |g_k k^p|.
  for (int order = 1; order <= 20; ++order) {
    const Wavelet w = Daubechies(order);
    const std::size_t f = w.length();
    ASSERT_EQ(f, 2u * static_cast<std::size_t>(order));
    double sum = 0;
    for (double h : w.rec_lo) sum += h;
    EXPECT_NEAR(sum, std::sqrt(2.0), 1e-14) << w.name;
    for (std::size_t m = 0; 2 * m < f; ++m) {
      double dot = 0;
      for (std::size_t k = 0; k + 2 * m < f; ++k) dot += w.rec_lo[k] * w.rec_lo[k + 2 * m];
      EXPECT_NEAR(dot, m == 0 ? 1.0 : 0.0, 1e-14) << w.name << " shift " << 2 * m;
    }
    for (int p = 0; p < std::min(order, 10); ++p) {
      double mom = 0, scale = 0;
      for (std::size_t k = 0; k < f; ++k) {
        const double term = w.dec_hi[k] * std::pow(static_cast<double>(k), p);
        mom += term;
        scale += std::abs(term);
      }
      EXPECT_LT(std::abs(mom), 1e-12 * scale) << w.name << " moment " << p;
    }
  }
  EXPECT_EQ(WaveletByName("haar")->rec_lo, Daubechies(1).rec_lo);
  EXPECT_FALSE(WaveletByName("db0"));
  EXPECT_FALSE(WaveletByName("db21"));
  EXPECT_FALSE(WaveletByName("sym4"));
  EXPECT_FALSE(WaveletByName("db4x"));
}

TEST(AnalysisWavelet, DecompositionEqualsPyWaveletsForEveryMode) {
  // Coefficients of pywt.wavedec and the multi-resolution components (pywt.waverec of one
  // coefficient array alone) agree to 1e-10 for signals of O(0.1): every mode, even and odd
  // lengths, db1 to db20, and level counts up to pywt.dwt_max_level (db4, N = 1000: 7).
  struct Setup {
    const char* wavelet;
    int levels;
    std::size_t n;
  };
  const Setup setups[] = {{"db4", 7, 1000}, {"db4", 6, 777},  {"db1", 9, 1023}, {"db2", 5, 1001},
                          {"db7", 4, 500},  {"db10", 3, 333}, {"db20", 2, 250}};
  std::vector<RefCase> cases;
  std::uint64_t seed = 1;
  for (WaveletMode mode : kAllModes)
    for (const Setup& s : setups)
      cases.push_back({s.wavelet, mode, s.levels, TestSignal(s.n, seed++), {}, {}});
  RunPywt(cases);
  if (HasFatalFailure()) return;
  double worst = 0;  // over all cases, reported as a test property (--gtest_output=xml)
  for (const RefCase& c : cases) {
    const std::string what = c.wavelet + " " + WaveletModeName(c.mode) +
                             " L=" + std::to_string(c.levels) + " N=" + std::to_string(c.x.size());
    const Wavelet w = *WaveletByName(c.wavelet);
    const auto coef = Wavedec(c.x, w, c.mode, c.levels);
    ASSERT_EQ(coef.size(), c.coef.size()) << what;
    for (std::size_t i = 0; i < coef.size(); ++i) {
      ASSERT_EQ(coef[i].size(), c.coef[i].size()) << what << " coefficient array " << i;
      EXPECT_LT(MaxAbsDiff(coef[i], c.coef[i]), 1e-10) << what << " coefficient array " << i;
      worst = std::max(worst, MaxAbsDiff(coef[i], c.coef[i]));
    }
    const Mra mra =
        MultiResolution(c.x, 1.0, {.wavelet = c.wavelet, .levels = c.levels, .mode = c.mode});
    ASSERT_EQ(c.mra.size(), static_cast<std::size_t>(c.levels) + 1) << what;
    ASSERT_EQ(mra.approx.size(), c.x.size());
    EXPECT_LT(MaxAbsDiff(mra.approx, c.mra[0]), 1e-10) << what << " A_L";
    for (int j = 1; j <= c.levels; ++j) {
      const auto& mine = mra.detail[static_cast<std::size_t>(j - 1)];
      const auto& ref = c.mra[static_cast<std::size_t>(c.levels - j + 1)];
      ASSERT_EQ(mine.size(), ref.size()) << what << " D" << j;
      EXPECT_LT(MaxAbsDiff(mine, ref), 1e-10) << what << " D" << j;
      worst = std::max(worst, MaxAbsDiff(mine, ref));
    }
    worst = std::max(worst, MaxAbsDiff(mra.approx, c.mra[0]));
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", worst);
  RecordProperty("max_abs_diff", buf);
}

TEST(AnalysisWavelet, DetailsAndApproximationSumToTheSignal) {
  // Synthesis is linear and inverts the analysis, so D1 + ... + DL + A_L = x to round-off (1e-14
  // of the signal's scale) in every mode, for N = 1024 and the odd N = 1001. In periodization
  // with N a multiple of 2^L the components are orthogonal projections, so their energies add up
  // to the signal's (relative 1e-12); an odd length at some level (padding) breaks this.
  for (WaveletMode mode : kAllModes) {
    for (std::size_t n : {1024u, 1001u}) {
      const auto x = TestSignal(n, 99);
      const Mra mra = MultiResolution(x, 128.0, {.mode = mode});
      ASSERT_EQ(mra.detail.size(), 7u);
      double worst = 0, energy = 0, parts = 0;
      for (std::size_t i = 0; i < n; ++i) {
        double s = mra.approx[i];
        parts += mra.approx[i] * mra.approx[i];
        for (const auto& d : mra.detail) {
          s += d[i];
          parts += d[i] * d[i];
        }
        worst = std::max(worst, std::abs(s - x[i]));
        energy += x[i] * x[i];
      }
      EXPECT_LT(worst, 1e-14) << WaveletModeName(mode) << " N=" << n;
      if (mode == WaveletMode::kPeriodization && n == 1024) {
        EXPECT_NEAR(parts, energy, 1e-12 * energy) << "N=" << n;
      }
    }
  }
}

TEST(AnalysisWavelet, BandsAreDyadicAndFig20BandIsD7At133Hz) {
  // Detail j covers [fs / 2^(j+1), fs / 2^j], A_L covers [0, fs / 2^(L+1)]. With fs = 128 Hz and
  // 7 levels: D1 = [32, 64], D7 = [0.5, 1], A7 = [0, 0.5]. The paper's 0.52-1.04 Hz component
  // (Fig. 20) is D7 of a 7-level analysis sampled at fs = 1.04 * 2^7 = 133.12 Hz.
  const auto x = TestSignal(1024, 1);
  const Mra m = MultiResolution(x, 128.0);
  ASSERT_EQ(m.detail_band.size(), 7u);
  EXPECT_DOUBLE_EQ(m.detail_band[0].low_hz, 32.0);
  EXPECT_DOUBLE_EQ(m.detail_band[0].high_hz, 64.0);
  EXPECT_DOUBLE_EQ(m.detail_band[6].low_hz, 0.5);
  EXPECT_DOUBLE_EQ(m.detail_band[6].high_hz, 1.0);
  EXPECT_DOUBLE_EQ(m.approx_band.low_hz, 0.0);
  EXPECT_DOUBLE_EQ(m.approx_band.high_hz, 0.5);
  for (std::size_t j = 1; j < 7; ++j)
    EXPECT_DOUBLE_EQ(m.detail_band[j].high_hz, m.detail_band[j - 1].low_hz);
  const Mra fig20 = MultiResolution(x, 133.12);
  EXPECT_NEAR(fig20.detail_band[6].low_hz, 0.52, 1e-12);
  EXPECT_NEAR(fig20.detail_band[6].high_hz, 1.04, 1e-12);
}

// 64 s at 128 Hz: eps_s = 0.02 + noise (sd 0.003) + Gaussian pulses of height 0.05 and width
// sigma_t at the given rate, each pulse shifted from its slot centre by up to +-5% of the period.
std::vector<double> PulseTrain(double rate_hz, double sigma_t, std::uint64_t seed) {
  const double fs = 128, duration = 64;
  const auto n = static_cast<std::size_t>(fs * duration);
  std::mt19937_64 gen(seed);
  auto uniform = [&] { return (static_cast<double>(gen() >> 11) + 0.5) * 0x1.0p-53; };
  std::vector<double> x(n, 0.02);
  for (std::size_t i = 0; i < n; i += 2) {
    const double r = std::sqrt(-2 * std::log(uniform())), a = 2 * kPi * uniform();
    x[i] += 0.003 * r * std::cos(a);
    x[i + 1] += 0.003 * r * std::sin(a);
  }
  const int pulses = static_cast<int>(std::lround(rate_hz * duration));
  for (int k = 0; k < pulses; ++k) {
    const double tc = (k + 0.5 + 0.1 * (uniform() - 0.5)) / rate_hz;
    for (std::size_t i = 0; i < n; ++i)
      x[i] += 0.05 * std::exp(-0.5 * std::pow((static_cast<double>(i) / fs - tc) / sigma_t, 2));
  }
  return x;
}

TEST(AnalysisWavelet, ClusterFrequencyRecoversThePulseRate) {
  // Pulse trains at 0.75, 1.5 and 3 Hz (48, 96, 192 pulses in 64 s), pulse widths 0.1, 0.06,
  // 0.03 s, so that each train's fundamental sits mid-band in D7 = [0.5, 1], D6 = [1, 2] and
  // D5 = [2, 4] Hz. The band test must find that level significant with the largest excess over
  // white noise of the same variance, and its positive peaks must count every pulse: frequency
  // within one pulse (1/64 Hz) of the rate.
  struct Train {
    double rate_hz, sigma_t;
    int level;
  };
  for (const Train& tr : {Train{0.75, 0.1, 7}, Train{1.5, 0.06, 6}, Train{3.0, 0.03, 5}}) {
    const auto x = PulseTrain(tr.rate_hz, tr.sigma_t, 42);
    const SignalAnalysis a = AnalyzeSignal(x, 128.0);
    ASSERT_EQ(a.wavelet.cluster_level, tr.level) << tr.rate_hz << " Hz";
    ASSERT_TRUE(a.wavelet.estimate.has_value());
    const WaveletClusterEstimate& est = *a.wavelet.estimate;
    EXPECT_NEAR(est.frequency_hz, tr.rate_hz, 1.0 / 64 + 1e-12) << tr.rate_hz << " Hz";
    EXPECT_DOUBLE_EQ(est.band.low_hz, 128.0 / std::ldexp(1.0, tr.level + 1));
    ASSERT_EQ(a.wavelet.levels.size(), 7u);
    EXPECT_TRUE(a.wavelet.levels[tr.level - 1].significant);
  }
}

TEST(AnalysisWavelet, ClusterFrequencyCountsSharpClustersOnce) {
  // Sharp clusters: 0.2 s rectangles every 2 s (0.5 Hz, 30 in 60 s at 100 Hz). Their harmonics
  // (sinc envelope, first zero at 5 Hz) put the largest variance in a band above 0.5 Hz where
  // each pulse rings as several peaks; counting in D_j + ... + D_L must still give 30 +- 1.
  std::vector<double> x(6000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = (i % 200 >= 100 && i % 200 < 120) ? 1 : 0;
  const SignalAnalysis a = AnalyzeSignal(x, 100.0);
  ASSERT_TRUE(a.wavelet.estimate.has_value());
  const WaveletClusterEstimate& est = *a.wavelet.estimate;
  EXPECT_GT(est.band.low_hz, 0.5);  // the energy band lies above the rate
  EXPECT_NEAR(est.frequency_hz, 0.5, 1.0 / 60 + 1e-12) << est.peaks << " peaks";
  EXPECT_DOUBLE_EQ(est.counted_band.low_hz, 100.0 / 256);
  EXPECT_DOUBLE_EQ(est.counted_band.high_hz, est.band.high_hz);
}

TEST(AnalysisWavelet, ClusterFrequencyCapIsAUserOptionOnly) {
  // A 10 Hz sine lies in D3 = [8, 16] Hz at fs = 128 and carries all the variance. Without a cap
  // (the default) D3 is the cluster band and counts one peak per period, 10 Hz (320 peaks in
  // 32 s, +-1). With a 5 Hz cap only D4..D7 (from 4 Hz down) are admissible; they hold only the
  // filters' leakage, so the band moves there or there is none.
  std::vector<double> x(4096);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = std::sin(2 * kPi * 10 * static_cast<double>(i) / 128);
  const SignalAnalysis all = AnalyzeSignal(x, 128.0);
  EXPECT_EQ(all.wavelet.cluster_level, 3);
  ASSERT_TRUE(all.wavelet.estimate.has_value());
  EXPECT_NEAR(all.wavelet.estimate->frequency_hz, 10.0, 1.0 / 32 + 1e-12);
  SignalAnalysisOptions cap;
  cap.max_cluster_hz = 5;
  const SignalAnalysis capped = AnalyzeSignal(x, 128.0, cap);
  EXPECT_TRUE(capped.wavelet.cluster_level == 0 || capped.wavelet.cluster_level >= 4)
      << capped.wavelet.cluster_level;
}

TEST(AnalysisWavelet, CountingNeedsALevelOfTheAnalysis) {
  const auto x = TestSignal(1024, 5);
  const Mra mra = MultiResolution(x, 128.0);
  EXPECT_THROW(CountWaveletClusters(mra, 128.0, 0), std::invalid_argument);
  EXPECT_THROW(CountWaveletClusters(mra, 128.0, 8), std::invalid_argument);
  EXPECT_NO_THROW(CountWaveletClusters(mra, 128.0, 7));
}

TEST(AnalysisWavelet, RejectsUnknownWaveletsAndTooManyLevels) {
  const auto x = TestSignal(500, 3);
  // db4 on 500 samples: floor(log2(500 / 7)) = 6 levels at most.
  EXPECT_EQ(DwtMaxLevel(500, 8), 6);
  EXPECT_EQ(DwtMaxLevel(896, 8), 7);
  EXPECT_EQ(DwtMaxLevel(895, 8), 6);
  EXPECT_THROW(MultiResolution(x, 10.0), std::invalid_argument);  // default 7 levels
  EXPECT_NO_THROW(MultiResolution(x, 10.0, {.levels = 6}));
  EXPECT_THROW(MultiResolution(x, 10.0, {.wavelet = "coif3", .levels = 3}), std::invalid_argument);
  EXPECT_THROW(MultiResolution(x, 0.0, {.levels = 3}), std::invalid_argument);
  try {
    MultiResolution(x, 10.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("allows 1..6 levels of db4"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(ParseWaveletMode("symmetric"), WaveletMode::kSymmetric);
  EXPECT_FALSE(ParseWaveletMode("smooth"));
}

}  // namespace
}  // namespace riser::analysis
