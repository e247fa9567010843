// A dot product whose order of additions does not depend on the instruction set of the build.
//
// Eigen's dot() and norm() sum in packets of its widest SIMD type: four doubles on AVX2
// (x86-64-v3), eight on AVX-512 (x86-64-v4). The partial sums, hence the last bits of the result,
// differ between the two, and the pressure solver's conjugate gradients carry such bits into the
// whole run. FixedOrderDot sums in Eigen 3.4's AVX2 order (Redux.h, LinearVectorizedTraversal, for
// vectors that start aligned, as Eigen's own are): two accumulators of four lanes over blocks of
// eight, the two added, one more packet of four if there is one, the four lanes added as
// (l0 + l2) + (l1 + l3), then the elements past the last packet one by one. So an AVX2 build
// gets the bits of Eigen's own dot(), and every other build the same bits (docs/determinism.md).
// The packets are GCC vector types: their operations are the IEEE operations lane by lane on any
// -march (split into SSE2 halves on the x86-64 baseline, one 256-bit operation or half of a 512-bit
// register otherwise), and without -ffp-contract nothing is fused.
#pragma once

#include <cstddef>
#include <cstring>

namespace riser::solver {

inline double FixedOrderDot(const double* a, const double* b, std::size_t n) {
  using V4 = double __attribute__((vector_size(32)));
  // The packets go by reference: a 32-byte vector returned by value changes the ABI without AVX
  // (GCC's -Wpsabi on the x86-64 baseline).
  const auto product = [a, b](std::size_t i, V4& out) {
    V4 x, y;
    std::memcpy(&x, a + i, sizeof x);
    std::memcpy(&y, b + i, sizeof y);
    out = x * y;
  };
  if (n == 0) return 0.0;
  const std::size_t end = n / 4 * 4;  // past the last whole packet
  if (end == 0) {                     // fewer than four: one by one, as Eigen
    double s = a[0] * b[0];
    for (std::size_t i = 1; i < n; ++i) s += a[i] * b[i];
    return s;
  }
  V4 s0, p;
  product(0, s0);
  if (end > 4) {
    V4 s1;
    product(4, s1);
    const std::size_t end2 = n / 8 * 8;
    for (std::size_t i = 8; i < end2; i += 8) {
      product(i, p);
      s0 += p;
      product(i + 4, p);
      s1 += p;
    }
    s0 += s1;
    if (end > end2) {
      product(end2, p);
      s0 += p;
    }
  }
  double s = (s0[0] + s0[2]) + (s0[1] + s0[3]);
  for (std::size_t i = end; i < n; ++i) s += a[i] * b[i];
  return s;
}

}  // namespace riser::solver
