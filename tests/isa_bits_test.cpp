// The bits of the solver's kernels do not depend on the instruction set of the build: an
// x86-64-v3 (AVX2) and an x86-64-v4 (AVX-512) build must give a run the same bits (CMakeLists.txt,
// RISER_ISA; docs/determinism.md, "The contract"). The golden values below were computed by the
// x86-64-v3 build of ee8a16f, with Eigen's own dot(), exp() and sqrt() on AVX2 packets; every build
// for x86-64-v3 or above must reproduce them to the bit. An x86-64 baseline build (no FMA in
// Eigen's packet polynomials) gives other bits by design and skips those checks. A change that
// alters the kernels' arithmetic on purpose must say so and update the constants
// (RISER_PRINT_GOLDENS=1 prints them; docs/determinism.md, "Regenerating the goldens").
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "bits_hash.h"
#include "solver/drag_difelice.h"
#include "solver/fixed_order_dot.h"

namespace riser::solver {
namespace {

// A fixed sequence of doubles of mixed sign and magnitude in (-1, 1) (an LCG's top 53 bits), the
// same on every machine.
std::vector<double> Sequence(std::size_t n, std::uint64_t seed) {
  std::vector<double> out(n);
  std::uint64_t s = seed;
  for (auto& x : out) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    x = 2.0 * static_cast<double>(s >> 11) * 0x1p-53 - 1.0;
  }
  return out;
}

constexpr bool kFmaLevel =
#if defined(__AVX2__) && defined(__FMA__)
    true;
#else
    false;
#endif

TEST(FixedOrderDot, IsExactOnIntegerVectorsOfEveryLengthUpTo40) {
  // Products and sums of integers below 2^53 are exact in any order, so the sum must equal the
  // integer sum: every element is added exactly once, whatever the length's remainder mod 8 and 4.
  for (std::size_t n = 0; n <= 40; ++n) {
    std::vector<double> a(n), b(n);
    std::int64_t exact = 0;
    for (std::size_t i = 0; i < n; ++i) {
      a[i] = static_cast<double>(static_cast<int>(i % 13) - 6);
      b[i] = static_cast<double>(3 * static_cast<int>(i) + 1);
      exact += static_cast<std::int64_t>(a[i]) * static_cast<std::int64_t>(b[i]);
    }
    EXPECT_EQ(FixedOrderDot(a.data(), b.data(), n), static_cast<double>(exact)) << "n = " << n;
  }
}

TEST(FixedOrderDot, HasTheBitsOfEigensAvx2DotOnEveryBuild) {
  // Golden values: Eigen 3.4's VectorXd::dot() in the x86-64-v3 build of ee8a16f, on Sequence()
  // vectors of these lengths (the pressure solve's vectors are the grid's cells, 1200 for the
  // demo). Eigen's dot() in an AVX-512 build differs in the last bit from n = 13 on (eight-lane
  // packets).
  struct Golden {
    std::size_t n;
    std::uint64_t bits;
  };
  const Golden golden[] = {
      {1, 0xbfb5172121a812cdULL},    {3, 0x3fa8025e4772a056ULL},  {4, 0x3fbc419c979168a4ULL},
      {7, 0xbfd59746b7b8378aULL},    {8, 0xbfea15ba083bab7cULL},  {13, 0xbff5e1bf8be13d07ULL},
      {16, 0xbffab1a0244a3ce0ULL},   {29, 0xc010c51008b72fb6ULL}, {100, 0xc0123a3a84999b45ULL},
      {1200, 0xbfe7b09fcfd0b608ULL},
  };
  for (const auto& g : golden) {
    const auto a = Sequence(g.n, 1), b = Sequence(g.n, 2);
    const double dot = FixedOrderDot(a.data(), b.data(), g.n);
    std::printf("n = %zu: dot %a, bits 0x%016llx\n", g.n, dot,
                static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(dot)));
    char line[64];
    std::snprintf(line, sizeof line, "{%zu, 0x%016llxULL},", g.n,
                  static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(dot)));
    riser::testing::PrintGolden("FixedOrderDot.HasTheBitsOfEigensAvx2DotOnEveryBuild", line);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(dot), g.bits) << "n = " << g.n;
  }
}

#if defined(__AVX2__) && !defined(__AVX512F__)
TEST(FixedOrderDot, EqualsEigensDotToTheBitInAnAvx2Build) {
  // The contract itself, where it can be checked: in an AVX2 build Eigen's packets are the four
  // doubles FixedOrderDot imitates, so the two agree to the bit at every length.
  for (std::size_t n = 0; n <= 300; ++n) {
    const auto a = Sequence(n, 10 + n), b = Sequence(n, 20 + n);
    const Eigen::Map<const Eigen::VectorXd> ea(a.data(), static_cast<Eigen::Index>(n));
    const Eigen::Map<const Eigen::VectorXd> eb(b.data(), static_cast<Eigen::Index>(n));
    const Eigen::VectorXd va = ea, vb = eb;  // Eigen-allocated (aligned), as the solver's
    EXPECT_EQ(std::bit_cast<std::uint64_t>(FixedOrderDot(a.data(), b.data(), n)),
              std::bit_cast<std::uint64_t>(n == 0 ? 0.0 : va.dot(vb)))
        << "n = " << n;
  }
}
#endif

TEST(DragBlock, SquareRootIsCorrectlyRounded) {
  // IEEE 754 rounds sqrt correctly, so std::sqrt is the reference to the bit, subnormals, zero
  // and exact squares included.
  Eigen::Array<double, kDragBlock, 1> x;
  const auto s = Sequence(kDragBlock, 3);
  for (int i = 0; i < kDragBlock; ++i) x[i] = std::ldexp(std::abs(s[i]), (i % 9) * 40 - 200);
  x[0] = 0.0;
  x[1] = 4.9e-324;  // the smallest subnormal
  x[2] = 2.25;      // 1.5^2 exactly
  const auto r = CorrectlyRoundedSqrt<kDragBlock>(x);
  for (int i = 0; i < kDragBlock; ++i)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(r[i]), std::bit_cast<std::uint64_t>(std::sqrt(x[i])))
        << "x = " << x[i];
  EXPECT_EQ(r[2], 1.5);
}

TEST(DragBlock, GenericExpIsWithinTwoUlpOfTheExponential) {
  // Cephes' expf polynomial (Eigen's pexp_float) is accurate to about 1 ulp; the reference is the
  // exponential in double, rounded once. Over the drag law's range of exponents (|z| < 40:
  // -a^2/2 and (2 - delta) ln eps_g) and the float range's ends, 2 ulp (2^-22 relative) bounds it.
  Eigen::Array<float, kDragBlock, 1> z;
  double worst = 0.0;
  for (int pass = 0; pass < 64; ++pass) {
    for (int i = 0; i < kDragBlock; ++i)
      z[i] = static_cast<float>(-87.0 + 175.0 * (pass * kDragBlock + i) / (64.0 * kDragBlock));
    const auto e = GenericExp<kDragBlock>(z);
    for (int i = 0; i < kDragBlock; ++i) {
      const double ref = std::exp(static_cast<double>(z[i]));
      const double rel = std::abs(e[i] / ref - 1.0);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 0x1p-22) << "z = " << z[i];
    }
  }
  std::printf("GenericExp against exp in double: worst relative error %.3g\n", worst);
  Eigen::Array<float, kDragBlock, 1> zero = Eigen::Array<float, kDragBlock, 1>::Zero();
  EXPECT_EQ(GenericExp<kDragBlock>(zero)[0], 1.0f);  // exp 0 = 1 exactly: the dilute limit
}

TEST(DragBlock, HasTheBitsOfTheAvx2BuildOnEveryFmaBuild) {
  // The block drag law over the same 40 x 64 inputs as Drag.BlockDragLawEqualsTheScalarLaw...
  // (eps_g in [0.37, 1], slip up to 10 m/s, Table 1 particle), hashed: the golden hash is the
  // x86-64-v3 build's of ee8a16f (Eigen's exp() and sqrt() on AVX2 packets).
  if (!kFmaLevel) GTEST_SKIP() << "x86-64 baseline build: other bits by design";
  const double d = 1e-4, rho_g = 1.2, mu = 1.5e-5;
  alignas(64) double eps[kDragBlock], slip_sq[kDragBlock], k[kDragBlock];
  std::vector<double> all;
  for (int pass = 0; pass < 40; ++pass) {
    for (int q = 0; q < kDragBlock; ++q) {
      const double t = (pass * kDragBlock + q) / (40.0 * kDragBlock);
      eps[q] = q % 7 == 0 ? 1.0 : 0.37 + 0.63 * std::fmod(t * 7.31, 1.0);
      slip_sq[q] = q % 11 == 0 ? 0.0 : 100.0 * std::pow(std::fmod(t * 3.17, 1.0), 6);
    }
    DiFeliceDragCoefficientBlock(d, rho_g, mu, eps, slip_sq, k);
    all.insert(all.end(), k, k + kDragBlock);
  }
  std::uint64_t h = riser::testing::kFnvOffset;
  riser::testing::MixBits(h, all.data(), all.size());
  std::printf("drag block hash 0x%016llx\n", static_cast<unsigned long long>(h));
  // The same inputs in an AVX-512 build with Eigen's exp() and sqrt() hash to 0x9623cc6c973770b3.
  char line[64];
  std::snprintf(line, sizeof line, "EXPECT_EQ(h, 0x%016llxULL);",
                static_cast<unsigned long long>(h));
  riser::testing::PrintGolden("DragBlock.HasTheBitsOfTheAvx2BuildOnEveryFmaBuild", line);
  EXPECT_EQ(h, 0x950200340753a0cbULL);
}

}  // namespace
}  // namespace riser::solver
