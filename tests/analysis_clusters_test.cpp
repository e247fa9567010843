// Soong's cluster criterion on synthetic signals whose clusters are known exactly.
#include "analysis/clusters.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace riser::analysis {
namespace {

// Two-pass mean and sample standard deviation, independent of the library's Welford update.
void MeanStd(const std::vector<double>& x, double& mean, double& sd) {
  mean = 0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double ss = 0;
  for (double v : x) ss += (v - mean) * (v - mean);
  sd = std::sqrt(ss / static_cast<double>(x.size() - 1));
}

TEST(AnalysisClusters, RectangularPulsesGiveExactCountDurationsAndTimeFraction) {
  // N = 1000 samples at 100 Hz (T = 10 s): zeros with five pulses of value 1, 20 samples each, at
  // samples 100-119, 300-319, ..., 900-919. 100 ones: mean = 0.1; sample variance
  // = (100 - 1000 * 0.01) / 999 = 90 / 999, sigma = 0.3001501, threshold = 0.1 + 2 sigma
  // = 0.7003002. Each edge is a jump 0 -> 1 between two samples, so the interpolated up-crossing
  // lies thr of a sample before the first 1 and the down-crossing 1 - thr after the last 1:
  // duration = (20 + 1 - 2 thr) / fs = (21 - 1.4006004) / 100 = 0.195994 s.
  const double fs = 100;
  std::vector<double> x(1000, 0.0);
  for (int p = 0; p < 5; ++p)
    for (int i = 0; i < 20; ++i) x[static_cast<std::size_t>(100 + 200 * p + i)] = 1.0;
  const ClusterStats s = DetectClusters(x, fs);
  const double sigma = std::sqrt(90.0 / 999.0);
  const double thr = 0.1 + 2 * sigma;
  const double tau = (21 - 2 * thr) / fs;
  EXPECT_NEAR(s.mean, 0.1, 1e-15);
  EXPECT_NEAR(s.stddev, sigma, 1e-14);
  EXPECT_NEAR(s.threshold, thr, 1e-14);
  ASSERT_EQ(s.count, 5u);
  EXPECT_EQ(s.edge_clusters_dropped, 0u);
  for (int p = 0; p < 5; ++p) {
    const Cluster& c = s.clusters[static_cast<std::size_t>(p)];
    EXPECT_NEAR(c.start_s, (100 + 200 * p - 1 + thr) / fs, 1e-12);
    EXPECT_NEAR(c.end_s, (119 + 200 * p + 1 - thr) / fs, 1e-12);
    EXPECT_EQ(c.first, static_cast<std::size_t>(100 + 200 * p));
    EXPECT_EQ(c.last, static_cast<std::size_t>(119 + 200 * p));
    EXPECT_DOUBLE_EQ(c.peak_eps_s, 1.0);
    EXPECT_DOUBLE_EQ(c.mean_eps_s, 1.0);
  }
  EXPECT_NEAR(s.mean_duration_s, tau, 1e-12);  // Eq. (34): all five equal
  EXPECT_NEAR(s.observation_s, 10.0, 1e-15);
  EXPECT_NEAR(s.time_fraction, 5 * tau / 10.0, 1e-12);  // 0.0979970
  EXPECT_NEAR(s.frequency_hz, 0.5, 1e-15);              // 5 clusters in 10 s
  EXPECT_DOUBLE_EQ(s.mean_eps_s_in_cluster, 1.0);
}

TEST(AnalysisClusters, TriangularPulsesGiveSamplingIndependentDurations) {
  // Triangles are piecewise linear, so the interpolated crossings are exact: a triangle of height
  // H and half-width W (s) over a zero baseline crosses the level thr at |t - t_c| = W (1 - thr/H),
  // duration 2 W (1 - thr / H) whatever the sampling. Baseline 0.02 is added to everything and
  // cancels in the duration. Pulses of half-widths 0.1, 0.2, 0.3 s and heights 0.1, 0.12, 0.14 at
  // 2, 5, 8 s; fs = 200 Hz, T = 10 s.
  const double fs = 200;
  const std::size_t n = 2000;
  const double base = 0.02;
  const double tc[] = {2.0, 5.0, 8.0}, hw[] = {0.1, 0.2, 0.3}, h[] = {0.1, 0.12, 0.14};
  std::vector<double> x(n, base);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    for (int p = 0; p < 3; ++p) x[i] += h[p] * std::max(0.0, 1 - std::abs(t - tc[p]) / hw[p]);
  }
  double mean = 0, sd = 0;
  MeanStd(x, mean, sd);
  const double thr = mean + 2 * sd;
  const ClusterStats s = DetectClusters(x, fs);
  EXPECT_NEAR(s.threshold, thr, 1e-14);
  ASSERT_EQ(s.count, 3u);
  double total = 0;
  for (int p = 0; p < 3; ++p) {
    const Cluster& c = s.clusters[static_cast<std::size_t>(p)];
    const double d = 2 * hw[p] * (1 - (thr - base) / h[p]);
    EXPECT_NEAR(c.duration_s(), d, 1e-12) << "pulse " << p;
    EXPECT_NEAR(0.5 * (c.start_s + c.end_s), tc[p], 1e-12);  // symmetric about the apex
    EXPECT_NEAR(c.peak_s, tc[p], 1e-12);                     // apex is on a sample
    EXPECT_NEAR(c.peak_eps_s, base + h[p], 1e-15);
    total += d;
  }
  EXPECT_NEAR(s.mean_duration_s, total / 3, 1e-12);
  EXPECT_NEAR(s.time_fraction, total / 10.0, 1e-12);
  EXPECT_NEAR(s.frequency_hz, 0.3, 1e-15);
}

TEST(AnalysisClusters, SigmaMultiplierSelectsTheStrongerPulses) {
  // 2000 zeros with four 10-sample pulses of heights 1, 2, 3, 4: mean = 10 * 10 / 2000 = 0.05,
  // sum x^2 = 10 * 30 = 300, variance = (300 - 2000 * 0.0025) / 1999 = 295 / 1999,
  // sigma = 0.3841537. Threshold 0.05 + k sigma: k = 2 -> 0.818 (all 4 pulses), k = 3 -> 1.202
  // (3), k = 6 -> 2.355 (2), k = 8 -> 3.123 (1), k = 11 -> 4.276 (none).
  std::vector<double> x(2000, 0.0);
  for (int p = 0; p < 4; ++p)
    for (int i = 0; i < 10; ++i) x[static_cast<std::size_t>(200 + 400 * p + i)] = p + 1.0;
  const std::pair<double, std::size_t> cases[] = {{2, 4}, {3, 3}, {6, 2}, {8, 1}, {11, 0}};
  for (const auto& [k, expected] : cases) {
    const ClusterStats s = DetectClusters(x, 50.0, k);
    EXPECT_NEAR(s.threshold, 0.05 + k * std::sqrt(295.0 / 1999.0), 1e-13);
    EXPECT_EQ(s.count, expected) << "k = " << k;
    if (expected == 0) {
      EXPECT_EQ(s.mean_duration_s, 0.0);
      EXPECT_EQ(s.time_fraction, 0.0);
      EXPECT_EQ(s.mean_eps_s_in_cluster, 0.0);
    } else {
      EXPECT_DOUBLE_EQ(s.clusters.front().peak_eps_s, 5.0 - static_cast<double>(expected));
    }
  }
}

TEST(AnalysisClusters, ClustersCutByTheRecordEndsAreDropped) {
  // 1000 samples at 100 Hz: value 1 on samples 0-29 (open at the start), 500-519 (complete) and
  // 980-999 (open at the end), 0 elsewhere. Only the middle one counts; the time fraction is its
  // duration over the whole 10 s record. 70 ones: mean 0.07, variance (70 - 1000 * 0.0049) / 999,
  // threshold 0.07 + 2 sigma = 0.5802; duration (21 - 2 thr) / fs.
  std::vector<double> x(1000, 0.0);
  for (int i = 0; i < 30; ++i) x[static_cast<std::size_t>(i)] = 1;
  for (int i = 500; i < 520; ++i) x[static_cast<std::size_t>(i)] = 1;
  for (int i = 980; i < 1000; ++i) x[static_cast<std::size_t>(i)] = 1;
  const ClusterStats s = DetectClusters(x, 100.0);
  const double thr = 0.07 + 2 * std::sqrt((70 - 1000 * 0.0049) / 999.0);
  ASSERT_EQ(s.count, 1u);
  EXPECT_EQ(s.edge_clusters_dropped, 2u);
  EXPECT_EQ(s.clusters[0].first, 500u);
  EXPECT_NEAR(s.mean_duration_s, (21 - 2 * thr) / 100, 1e-12);
  EXPECT_NEAR(s.time_fraction, (21 - 2 * thr) / 100 / 10, 1e-12);
  EXPECT_NEAR(s.frequency_hz, 0.1, 1e-15);
}

TEST(AnalysisClusters, ConstantSignalHasNoClustersAndShortInputIsRejected) {
  const std::vector<double> flat(100, 0.05);
  const ClusterStats s = DetectClusters(flat, 10.0);
  EXPECT_EQ(s.stddev, 0.0);
  EXPECT_EQ(s.count, 0u);  // no sample exceeds the threshold = mean (strict >)
  EXPECT_EQ(s.time_fraction, 0.0);
  const std::vector<double> one = {0.1};
  EXPECT_THROW(DetectClusters(one, 10.0), std::invalid_argument);
  EXPECT_THROW(DetectClusters(flat, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace riser::analysis
