// The DSMC guard's bounds on one collision group (DsmcCollisions::RunGuardedSubsteps): the largest
// collision probability of any parcel and Nanbu's N_p P_ik, from the spread of the group's
// velocities about their mean. BoundGroupPair gives two groups' bounds with BoundGroup's bits.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

namespace riser::solver {

// Bounds for the guard on one group, about its mean velocity c = v - <v>:
//   max_i P_i <= rate_dt / (N_p - 1) ((N_p - 2) c1 + sqrt(N_p sum c^2)),
// from |v_i - v_k| <= |c_i| + |c_k| and Cauchy-Schwarz for sum |c_k|, and for Nanbu's
//   max_ik N_p P_ik <= N_p rate_dt / (N_p - 1) (c1 + c2).
// Returns gmax = c1 + c2 and the two bounds per unit rate_dt.
struct GroupBound {
  double gmax = 0;
  double p_max_per_rate = 0;
  double pair_per_rate = 0;
};

inline GroupBound BoundGroup(const double* u, const double* v, std::size_t b, std::size_t e) {
  GroupBound out;
  const std::size_t np = e - b;
  if (np < 2) return out;
  double su = 0, sv = 0;
  for (std::size_t i = b; i < e; ++i) {
    su += u[i];
    sv += v[i];
  }
  const double npd = static_cast<double>(np);
  const double mu = su / npd;
  const double mv = sv / npd;
  double c1sq = 0, c2sq = 0, sum_sq = 0;
  for (std::size_t i = b; i < e; ++i) {
    const double cx = u[i] - mu;
    const double cy = v[i] - mv;
    const double csq = cx * cx + cy * cy;
    sum_sq += csq;
    if (csq > c1sq) {
      c2sq = c1sq;
      c1sq = csq;
    } else if (csq > c2sq) {
      c2sq = csq;
    }
  }
  const double c1 = std::sqrt(c1sq);
  const double c2 = std::sqrt(c2sq);
  out.gmax = c1 + c2;
  out.p_max_per_rate = ((npd - 2.0) * c1 + std::sqrt(npd * sum_sq)) / (npd - 1.0);
  out.pair_per_rate = npd * (c1 + c2) / (npd - 1.0);
  return out;
}

// BoundGroup for two groups at once, [b0, e0) in lane 0 and [b1, e1) in lane 1 of SSE2 packets,
// each of at least two parcels: the same operations in the same order, lane by lane, so the same
// bits. A lane past the end of its group keeps its sums and top two (blends). The top two |c|^2 are
// tracked without branches: with csq not a NaN, c2 <- max(c2, min(c1, csq)) and c1 <- max(c1, csq)
// are BoundGroup's two if-branches (exact selections); a NaN csq, which BoundGroup's comparisons
// skip, is masked out of both. A cell's two groups' serial sums, divisions and square roots so run
// side by side, with no branches on the top two (which mispredict on groups of about 8 parcels;
// docs/performance.md). Bit-exactness with BoundGroup: docs/determinism.md.
inline void BoundGroupPair(const double* u, const double* v, std::size_t b0, std::size_t e0,
                           std::size_t b1, std::size_t e1, GroupBound& g0, GroupBound& g1) {
#if !defined(__SSE4_1__)
  // A build for the x86-64 baseline (no blendv): one group after the other.
  g0 = BoundGroup(u, v, b0, e0);
  g1 = BoundGroup(u, v, b1, e1);
#else
  const std::size_t n0 = e0 - b0, n1 = e1 - b1;
  const std::size_t n_max = std::max(n0, n1);
  const __m128d npd = _mm_set_pd(static_cast<double>(n1), static_cast<double>(n0));
  const __m128d zero = _mm_setzero_pd();
  // The element i of each group; past its end, its last element (a load inside the group, without
  // a branch), which the blends below leave unused.
  const auto at = [&](const double* q, std::size_t i) {
    const std::size_t i0 = i < n0 ? i : n0 - 1, i1 = i < n1 ? i : n1 - 1;
    return _mm_loadh_pd(_mm_load_sd(q + b0 + i0), q + b1 + i1);
  };
  const auto active = [&](std::size_t i) {
    return _mm_cmplt_pd(_mm_set1_pd(static_cast<double>(i)), npd);
  };
  __m128d su = zero, sv = zero;
  for (std::size_t i = 0; i < n_max; ++i) {
    const __m128d on = active(i);
    su = _mm_blendv_pd(su, _mm_add_pd(su, at(u, i)), on);
    sv = _mm_blendv_pd(sv, _mm_add_pd(sv, at(v, i)), on);
  }
  const __m128d mu = _mm_div_pd(su, npd);
  const __m128d mv = _mm_div_pd(sv, npd);
  __m128d c1sq = zero, c2sq = zero, sum_sq = zero;
  for (std::size_t i = 0; i < n_max; ++i) {
    const __m128d on = active(i);
    const __m128d cx = _mm_sub_pd(at(u, i), mu);
    const __m128d cy = _mm_sub_pd(at(v, i), mv);
    const __m128d csq = _mm_add_pd(_mm_mul_pd(cx, cx), _mm_mul_pd(cy, cy));
    sum_sq = _mm_blendv_pd(sum_sq, _mm_add_pd(sum_sq, csq), on);
    const __m128d rank = _mm_and_pd(on, _mm_cmpord_pd(csq, csq));
    c2sq = _mm_blendv_pd(c2sq, _mm_max_pd(c2sq, _mm_min_pd(c1sq, csq)), rank);
    c1sq = _mm_blendv_pd(c1sq, _mm_max_pd(c1sq, csq), rank);
  }
  const __m128d c1 = _mm_sqrt_pd(c1sq);
  const __m128d c2 = _mm_sqrt_pd(c2sq);
  const __m128d one = _mm_set1_pd(1.0), two = _mm_set1_pd(2.0);
  const __m128d gmax = _mm_add_pd(c1, c2);
  const __m128d p_max = _mm_div_pd(
      _mm_add_pd(_mm_mul_pd(_mm_sub_pd(npd, two), c1), _mm_sqrt_pd(_mm_mul_pd(npd, sum_sq))),
      _mm_sub_pd(npd, one));
  const __m128d pair = _mm_div_pd(_mm_mul_pd(npd, _mm_add_pd(c1, c2)), _mm_sub_pd(npd, one));
  alignas(16) double out_gmax[2], out_p[2], out_pair[2];
  _mm_store_pd(out_gmax, gmax);
  _mm_store_pd(out_p, p_max);
  _mm_store_pd(out_pair, pair);
  g0 = {out_gmax[0], out_p[0], out_pair[0]};
  g1 = {out_gmax[1], out_p[1], out_pair[1]};
#endif
}

}  // namespace riser::solver
