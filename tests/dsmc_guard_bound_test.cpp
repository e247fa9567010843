// The DSMC guard's group bounds (solver/group_bound.h): BoundGroupPair must give BoundGroup's bits
// for both of its groups, and the bounds must bound what they claim to.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "solver/group_bound.h"
#include "solver/rng.h"

namespace riser::solver {
namespace {

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameBits(const GroupBound& a, const GroupBound& b, const char* what) {
  EXPECT_TRUE(SameBits(a.gmax, b.gmax)) << what << ": gmax " << a.gmax << " vs " << b.gmax;
  EXPECT_TRUE(SameBits(a.p_max_per_rate, b.p_max_per_rate))
      << what << ": p_max " << a.p_max_per_rate << " vs " << b.p_max_per_rate;
  EXPECT_TRUE(SameBits(a.pair_per_rate, b.pair_per_rate))
      << what << ": pair " << a.pair_per_rate << " vs " << b.pair_per_rate;
}

// Two adjacent groups [0, n0) and [n0, n0 + n1) of the arrays, as in a cell.
void ExpectPairGivesBoundGroupsBits(const std::vector<double>& u, const std::vector<double>& v,
                                    std::size_t n0, std::size_t n1) {
  const GroupBound s0 = BoundGroup(u.data(), v.data(), 0, n0);
  const GroupBound s1 = BoundGroup(u.data(), v.data(), n0, n0 + n1);
  GroupBound p0, p1;
  BoundGroupPair(u.data(), v.data(), 0, n0, n0, n0 + n1, p0, p1);
  ExpectSameBits(p0, s0, "first group");
  ExpectSameBits(p1, s1, "second group");
}

TEST(DsmcGuard, TwoGroupsAtOnceGiveEachGroupsBoundBitForBit) {
  // Every pair of sizes 2..24 (equal, either one longer), velocities of riser scale with a mean
  // drift, so the sums, the division by N_p, the top two and the square roots all round.
  const CounterRng rng(11, RngPurpose::kInitialState);
  std::uint64_t draw = 0;
  for (std::size_t n0 = 2; n0 <= 24; ++n0) {
    for (std::size_t n1 = 2; n1 <= 24; ++n1) {
      std::vector<double> u(n0 + n1), v(n0 + n1);
      for (std::size_t i = 0; i < u.size(); ++i) {
        double r[4];
        rng.Uniform4(draw++, i, 0, r);
        u[i] = 0.3 * (r[0] - 0.5) + 0.01 * static_cast<double>(n0);
        v[i] = 2.0 * r[1] + 1.0 / 3.0;
      }
      ExpectPairGivesBoundGroupsBits(u, v, n0, n1);
    }
  }
}

TEST(DsmcGuard, TwoGroupsAtOnceKeepBoundGroupsBitsOnTiesZerosAndNonFiniteSpeeds) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  // Ties for the top two (equal velocities at the ends and inside).
  ExpectPairGivesBoundGroupsBits({1, -1, 1, -1, 0, 2, 2, 2, 0}, {0, 0, 0, 0, 1, 1, 1, 1, 1}, 4, 5);
  // All -0.0 in the first group (BoundGroup's sums stay -0.0), the second group longer, so
  // that the first lane runs past its end.
  ExpectPairGivesBoundGroupsBits({-0.0, -0.0, 1, 2, 3, 4}, {-0.0, -0.0, 0, 1, 0, 1}, 2, 4);
  // A NaN speed, skipped by BoundGroup's top-two comparisons but not by its sums.
  ExpectPairGivesBoundGroupsBits({0.5, nan, 0.1, 0.2, 0.3, 0.4, 0.7}, {1, 1, 1, 2, 3, 4, 5}, 3, 4);
  ExpectPairGivesBoundGroupsBits({0.5, 0.2, 0.1, 0.2, 0.3, nan, 0.7}, {1, 1, 1, 2, 3, 4, 5}, 3, 4);
  // Overflowing squares and an infinite speed.
  ExpectPairGivesBoundGroupsBits({1e200, -1e200, 0, 3, inf, 1}, {0, 0, 1, 1, 0, 0}, 3, 3);
}

TEST(DsmcGuard, GroupBoundsBoundTheLargestCollisionProbabilityAndNanbusPairTerm) {
  // P_i / rate_dt = sum_k |g_ik| / (N_p - 1) over the other parcels k (Eq. 1 per unit
  // rate_dt), and Nanbu's N_p P_ik / rate_dt = N_p |g_ik| / (N_p - 1). BoundGroup claims
  //   max_i sum_k |g_ik| / (N_p - 1) <= p_max_per_rate,  N_p max_ik |g_ik| / (N_p - 1) <= pair.
  // Checked directly for random groups of 2 to 40 parcels, with a relative slack of 1e-12 for
  // the rounding of either side.
  const CounterRng rng(5, RngPurpose::kInitialState);
  for (std::size_t np = 2; np <= 40; ++np) {
    for (std::uint64_t trial = 0; trial < 20; ++trial) {
      std::vector<double> u(np), v(np);
      for (std::size_t i = 0; i < np; ++i) {
        double r[4];
        rng.Uniform4(np * 100 + trial, i, 0, r);
        u[i] = r[0] - 0.5 + (trial % 3 == 0 ? 5.0 * r[2] * r[2] * r[2] : 0.0);  // some outliers
        v[i] = 3.0 * r[1];
      }
      const GroupBound b = BoundGroup(u.data(), v.data(), 0, np);
      double max_sum = 0, max_g = 0;
      for (std::size_t i = 0; i < np; ++i) {
        double sum = 0;
        for (std::size_t k = 0; k < np; ++k) {
          const double g = std::hypot(u[i] - u[k], v[i] - v[k]);
          sum += g;
          max_g = std::max(max_g, g);
        }
        max_sum = std::max(max_sum, sum);
      }
      const double n = static_cast<double>(np);
      EXPECT_LE(max_sum / (n - 1.0), b.p_max_per_rate * (1 + 1e-12)) << np << " parcels";
      EXPECT_LE(n * max_g / (n - 1.0), b.pair_per_rate * (1 + 1e-12)) << np << " parcels";
      EXPECT_LE(max_g, b.gmax * (1 + 1e-12)) << np << " parcels";
    }
  }
}

}  // namespace
}  // namespace riser::solver
