// casespec::DeriveRunSeed: the seeds of an ensemble's runs.
#include "casespec/run_seed.h"

#include <gtest/gtest.h>

#include <set>

namespace riser::casespec {
namespace {

// Golden values: the published first outputs of SplitMix64 seeded with 0 are e220a8397b1dcdaf,
// 6e789e6aa1b965f4, 06c45d188009454f (Vigna's splitmix64.c); seed index i is output i + 1. The
// other values were computed once with an independent Python transcription of the same formula.
TEST(RunSeed, MatchesSplitMix64ReferenceOutputs) {
  EXPECT_EQ(DeriveRunSeed(0, 0), 0xe220a8397b1dcdafull);
  EXPECT_EQ(DeriveRunSeed(0, 1), 0x6e789e6aa1b965f4ull);
  EXPECT_EQ(DeriveRunSeed(0, 2), 0x06c45d188009454full);
  EXPECT_EQ(DeriveRunSeed(42, 0), 0xbdd732262feb6e95ull);
  EXPECT_EQ(DeriveRunSeed(42, 7), 0xccf635ee9e9e2fa4ull);
  EXPECT_EQ(DeriveRunSeed(2024, 9999), 0x3638957b3cede4d0ull);
  EXPECT_EQ(DeriveRunSeed(~0ull, 3), 0x6d1db36ccba982d2ull);
}

TEST(RunSeed, IndexZeroIsNotTheBaseSeed) {
  for (std::uint64_t base : {0ull, 1ull, 42ull, 123456789ull}) {
    EXPECT_NE(DeriveRunSeed(base, 0), base);
  }
}

TEST(RunSeed, TenThousandIndicesGiveDistinctSeeds) {
  for (std::uint64_t base : {0ull, 1ull, 0x9E3779B97F4A7C15ull}) {
    std::set<std::uint64_t> seen;
    for (std::uint32_t i = 0; i < 10000; ++i) seen.insert(DeriveRunSeed(base, i));
    EXPECT_EQ(seen.size(), 10000u);
  }
}

TEST(RunSeed, NeighbouringBaseSeedsDoNotShareRunSeeds) {
  std::set<std::uint64_t> seen;
  for (std::uint64_t base = 1; base <= 10; ++base) {
    for (std::uint32_t i = 0; i < 100; ++i) seen.insert(DeriveRunSeed(base, i));
  }
  EXPECT_EQ(seen.size(), 1000u);
}

}  // namespace
}  // namespace riser::casespec
