#include "analysis/statistics.h"

#include <gtest/gtest.h>

#include <vector>

namespace riser::analysis {
namespace {

TEST(EnsembleStatistics, MeanStddevAndStudentInterval) {
  // Values 1..5: mean 3, sample variance sum((x-3)^2)/4 = 10/4 = 2.5, s = 1.5811388;
  // 95% half-width = t_{0.975,4} s / sqrt(5) = 2.776445 * 1.5811388 / 2.2360680 = 1.9632432.
  const std::vector<double> x = {1, 2, 3, 4, 5};
  const SampleStats s = Summarize(x);
  EXPECT_EQ(s.n, 5u);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_NEAR(s.stddev, 1.5811388300841898, 1e-14);
  EXPECT_NEAR(s.ci95_half, 1.9632432, 1e-6);
}

TEST(EnsembleStatistics, SingleSeedHasNoSpread) {
  const std::vector<double> x = {0.42};
  const SampleStats s = Summarize(x);
  EXPECT_EQ(s.n, 1u);
  EXPECT_DOUBLE_EQ(s.mean, 0.42);
  EXPECT_EQ(s.stddev, 0.0);
  EXPECT_EQ(s.ci95_half, 0.0);
}

TEST(EnsembleStatistics, WelfordStaysAccurateForLargeOffset) {
  // 1e9 + {0, 1, 2}: variance 1 exactly; the naive sum-of-squares formula loses it to round-off.
  const std::vector<double> x = {1e9, 1e9 + 1, 1e9 + 2};
  EXPECT_NEAR(Summarize(x).stddev, 1.0, 1e-9);
}

TEST(EnsembleStatistics, StudentQuantileApproachesNormal) {
  // Table values (A&S 26.10) and the large-dof limit z_{0.975} = 1.959964; t_{0.975,60} = 2.000298,
  // t_{0.975,120} = 1.979930.
  EXPECT_NEAR(StudentT975(1), 12.706205, 1e-6);
  EXPECT_NEAR(StudentT975(30), 2.042272, 1e-6);
  EXPECT_NEAR(StudentT975(60), 2.000298, 2e-5);
  EXPECT_NEAR(StudentT975(120), 1.979930, 1e-5);
  EXPECT_NEAR(StudentT975(1000000), 1.959964, 1e-5);
  EXPECT_THROW(StudentT975(0), std::invalid_argument);
}

}  // namespace
}  // namespace riser::analysis
