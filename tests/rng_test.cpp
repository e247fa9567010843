// The counter-based generator: open-interval uniforms and reproducibility by key and counter.
#include "solver/rng.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace riser::solver {
namespace {

TEST(CounterRng, UnitValuesStayInsideTheOpenInterval) {
  // The extreme words map to 2^-53 and 1 - 2^-53 exactly; neither end is reached.
  EXPECT_EQ(CounterRng::ToUnit(0), 0x1.0p-53);
  EXPECT_EQ(CounterRng::ToUnit(~std::uint64_t{0}), 1.0 - 0x1.0p-53);
  EXPECT_LT(CounterRng::ToUnit(~std::uint64_t{0}), 1.0);
  EXPECT_GT(CounterRng::ToUnit(0), 0.0);
}

TEST(CounterRng, DrawsArePureFunctionsOfKeyAndCounter) {
  const CounterRng a(42, RngPurpose::kInflow), b(42, RngPurpose::kInflow);
  const CounterRng other_seed(43, RngPurpose::kInflow), other_purpose(42, RngPurpose::kTracking);
  EXPECT_EQ(a.Uniform(7, 3, 0), b.Uniform(7, 3, 0));
  EXPECT_NE(a.Uniform(7, 3, 0), a.Uniform(7, 3, 1));
  EXPECT_NE(a.Uniform(7, 3, 0), other_seed.Uniform(7, 3, 0));
  EXPECT_NE(a.Uniform(7, 3, 0), other_purpose.Uniform(7, 3, 0));
}

TEST(CounterRng, UniformMeanAndNormalVarianceAreRight) {
  // 1e5 uniforms: mean 1/2 with standard error sqrt(1/12 / 1e5) = 9.1e-4 (test at 5 sigma);
  // 2e5 normals: variance 1 with standard error sqrt(2 / 2e5) = 3.2e-3 (test at 5 sigma).
  const CounterRng r(1, RngPurpose::kInitialState);
  double su = 0, sn = 0, sn2 = 0;
  const int n = 100000;
  for (int k = 0; k < n; ++k) {
    su += r.Uniform(0, static_cast<std::uint64_t>(k), 0);
    double z[2];
    r.Normal2(0, static_cast<std::uint64_t>(k), 1, z);
    sn += z[0] + z[1];
    sn2 += z[0] * z[0] + z[1] * z[1];
  }
  EXPECT_NEAR(su / n, 0.5, 5 * 9.1e-4);
  EXPECT_NEAR(sn2 / (2 * n) - (sn / (2 * n)) * (sn / (2 * n)), 1.0, 5 * 3.2e-3);
}

}  // namespace
}  // namespace riser::solver
