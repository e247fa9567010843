// The counter-based generator: open-interval uniforms and reproducibility by key and counter.
#include "solver/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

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

// Random123's published known answers for Philox4x32-10 (its kat_vectors file), reached through
// PartnerRng's counter layout (id bits 0-31, step bits 0-31, sub-step, id bits 32-47 | step bits
// 32-47 << 16; key = the seed's low and high words), and R = ToUnit(r1 2^32 + r0). Matching all
// three pins the multipliers, the key schedule, the rounds and the layout, in the scalar draw and
// in the batch (whose SIMD passes take four ids at a time; 6 copies also run its tail).
TEST(PartnerRng, GivesRandom123KnownAnswersThroughItsCounterLayout) {
  struct Kat {
    std::uint64_t seed, step, id;
    std::uint32_t substep;
    std::uint64_t r1r0;  // the first two output words of the vector, r1 2^32 + r0
  };
  const Kat kats[] = {
      // ctr (0, 0, 0, 0), key (0, 0) -> 6627e8d5 e169c58d ...
      {0, 0, 0, 0, 0xe169c58d6627e8d5},
      // ctr (ffffffff x 4), key (ffffffff x 2) -> 408f276d 41c83b0e ...
      {~std::uint64_t{0}, 0xffffffffffff, 0xffffffffffff, 0xffffffff, 0x41c83b0e408f276d},
      // ctr (243f6a88 85a308d3 13198a2e 03707344), key (a4093822 299f31d0) -> d16cfe09 94fdcceb
      {0x299f31d0a4093822, 0x037085a308d3, 0x7344243f6a88, 0x13198a2e, 0x94fdccebd16cfe09},
  };
  for (const Kat& k : kats) {
    const PartnerRng rng(k.seed);
    const double want = CounterRng::ToUnit(k.r1r0);
    EXPECT_EQ(rng.Uniform(k.step, k.id, k.substep), want);
    std::vector<std::uint64_t> ids(6, k.id);
    std::vector<double> out(6, -1.0);
    EXPECT_TRUE(rng.UniformBatch(k.step, k.substep, ids.data(), ids.size(), out.data()));
    for (double r : out) EXPECT_EQ(r, want);
  }
}

// A 64-bit mix (splitmix64's finaliser) for test ids spread over the 48 bits of the counter.
std::uint64_t MixedId(std::uint64_t k) {
  std::uint64_t z = k * 0x9e3779b97f4a7c15;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9;
  z = (z ^ (z >> 27)) * 0x94d049bb133111eb;
  return (z ^ (z >> 31)) & (PartnerRng::kLimit - 1);
}

TEST(PartnerRng, BatchGivesTheScalarDrawBitForBitForAnyCount) {
  // Counts 0..21 cover empty cells, whole SIMD passes and every tail length; steps on both sides
  // of 2^32 and ids with their upper 16 bits set exercise the fourth counter word.
  const PartnerRng rng(0x123456789abcdef0);
  for (std::uint64_t step : {std::uint64_t{0}, std::uint64_t{77}, std::uint64_t{0xffffffff},
                             std::uint64_t{0x123400000007}}) {
    for (std::uint32_t sub : {0u, 3u}) {
      for (std::size_t n = 0; n <= 21; ++n) {
        std::vector<std::uint64_t> ids(n);
        for (std::size_t i = 0; i < n; ++i) ids[i] = MixedId(step * 131 + n * 29 + i);
        std::vector<double> out(n, -1.0);
        ASSERT_TRUE(rng.UniformBatch(step, sub, ids.data(), n, out.data()));
        for (std::size_t i = 0; i < n; ++i) {
          ASSERT_EQ(out[i], rng.Uniform(step, ids[i], sub)) << "n " << n << " slot " << i;
        }
      }
    }
  }
}

TEST(PartnerRng, BatchReportsAnIdOrAStepBeyondTheCounter) {
  // An id of 2^48 would share the counter of id 0 (its bit 48 falls outside the layout); it is
  // reported wherever it sits: in a SIMD pass (slot 1 of 6) or in the tail (slot 5).
  const PartnerRng rng(5);
  std::vector<double> out(6);
  for (std::size_t slot : {std::size_t{1}, std::size_t{5}}) {
    std::vector<std::uint64_t> ids = {1, 2, 3, 4, 5, 6};
    ids[slot] = PartnerRng::kLimit;
    EXPECT_FALSE(rng.UniformBatch(9, 0, ids.data(), ids.size(), out.data())) << "slot " << slot;
    ids[slot] = PartnerRng::kLimit - 1;
    EXPECT_TRUE(rng.UniformBatch(9, 0, ids.data(), ids.size(), out.data())) << "slot " << slot;
  }
  const std::uint64_t ids[2] = {1, 2};
  EXPECT_FALSE(rng.UniformBatch(PartnerRng::kLimit, 0, ids, 2, out.data()));
  EXPECT_TRUE(rng.UniformBatch(PartnerRng::kLimit - 1, 0, ids, 2, out.data()));
}

TEST(PartnerRng, DrawsOfNeighbouringIdsAreUniformAndUncorrelated) {
  // 2e5 draws for consecutive ids (the ids of parcels injected together): mean 1/2 with standard
  // error sqrt(1/12 / n) = 6.5e-4, variance 1/12 with standard error sqrt(1/180 / n) = 1.7e-4
  // (the variance of (R - 1/2)^2 is 1/80 - 1/144 = 1/180), and the correlation of the draws of
  // ids i and i + 1, and of the same id at successive steps, 0 with standard error 1/sqrt(n) =
  // 2.2e-3. All tested at 5 sigma.
  const PartnerRng rng(2024);
  const std::size_t n = 200000;
  std::vector<std::uint64_t> ids(n + 1);
  for (std::size_t i = 0; i <= n; ++i) ids[i] = 1000 + i;
  std::vector<double> a(n + 1), b(n + 1);
  ASSERT_TRUE(rng.UniformBatch(40, 0, ids.data(), n + 1, a.data()));
  ASSERT_TRUE(rng.UniformBatch(41, 0, ids.data(), n + 1, b.data()));
  double s = 0, s2 = 0, c_id = 0, c_step = 0;
  for (std::size_t i = 0; i < n; ++i) {
    s += a[i];
    s2 += (a[i] - 0.5) * (a[i] - 0.5);
    c_id += (a[i] - 0.5) * (a[i + 1] - 0.5);
    c_step += (a[i] - 0.5) * (b[i] - 0.5);
  }
  const double nd = static_cast<double>(n);
  EXPECT_NEAR(s / nd, 0.5, 5 * 6.5e-4);
  EXPECT_NEAR(s2 / nd, 1.0 / 12.0, 5 * 1.7e-4);
  EXPECT_NEAR(12.0 * c_id / nd, 0.0, 5 * 2.2e-3);  // correlation = covariance / (1/12)
  EXPECT_NEAR(12.0 * c_step / nd, 0.0, 5 * 2.2e-3);
}

}  // namespace
}  // namespace riser::solver
