#include "solver/rng.h"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace riser::solver {

bool PartnerRng::UniformBatch(std::uint64_t step, std::uint32_t substep, const std::uint64_t* id,
                              std::size_t n, double* out) const {
  std::uint64_t high = step >> 48;  // any bit at or above 2^48 of the step or of an id
  std::size_t i = 0;
#if defined(__AVX2__)
  // Four counters at a time, one per 64-bit lane, each word of the counter in the low 32 bits of
  // its lane. vpmuludq multiplies the low 32 bits of each lane into the full 64-bit product, so a
  // round is Random123's _philox4x32round lane by lane:
  //   (x0, x1, x2, x3) <- (hi(M1 x2) ^ x1 ^ k0, lo(M1 x2), hi(M0 x0) ^ x3 ^ k1, lo(M0 x0)).
  // The lanes keep the whole product for lo(...) and so carry junk in their upper 32 bits; a
  // lane's low 32 bits never depend on them (vpmuludq ignores them, xor works bit by bit), and
  // the output below shifts them out or masks them off.
  std::uint32_t k0[10], k1[10];  // the key of each round (Random123's _philox4x32bumpkey)
  k0[0] = key_.v[0];
  k1[0] = key_.v[1];
  for (int r = 1; r < 10; ++r) {
    k0[r] = k0[r - 1] + PHILOX_W32_0;
    k1[r] = k1[r - 1] + PHILOX_W32_1;
  }
  const __m256i m0 = _mm256_set1_epi64x(PHILOX_M4x32_0);
  const __m256i m1 = _mm256_set1_epi64x(PHILOX_M4x32_1);
  const __m256i low32 = _mm256_set1_epi64x(0xffffffff);
  const __m256i step_lo = _mm256_set1_epi64x(static_cast<std::uint32_t>(step));
  const __m256i sub = _mm256_set1_epi64x(substep);
  const __m256i step_hi =
      _mm256_set1_epi64x(static_cast<std::int64_t>(((step >> 32) & 0xffff) << 16));
  const __m256i id_hi_mask = _mm256_set1_epi64x(0xffff);
  const __m256i exponent = _mm256_set1_epi64x(0x4330000000000000);  // the bits of 2^52
  const __m256d two52 = _mm256_set1_pd(0x1.0p52);
  const __m256d half = _mm256_set1_pd(0.5), ulp = _mm256_set1_pd(0x1.0p-52);
  __m256i high_ids = _mm256_setzero_si256();
  for (; i + 4 <= n; i += 4) {
    const __m256i ids = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(id + i));
    const __m256i id_hi = _mm256_srli_epi64(ids, 32);
    high_ids = _mm256_or_si256(high_ids, _mm256_srli_epi64(ids, 48));
    __m256i x0 = ids, x1 = step_lo, x2 = sub;
    __m256i x3 = _mm256_or_si256(_mm256_and_si256(id_hi, id_hi_mask), step_hi);
    for (int r = 0; r < 10; ++r) {
      const __m256i p0 = _mm256_mul_epu32(x0, m0);
      const __m256i p1 = _mm256_mul_epu32(x2, m1);
      x0 = _mm256_xor_si256(_mm256_xor_si256(_mm256_srli_epi64(p1, 32), x1),
                            _mm256_set1_epi64x(k0[r]));
      x2 = _mm256_xor_si256(_mm256_xor_si256(_mm256_srli_epi64(p0, 32), x3),
                            _mm256_set1_epi64x(k1[r]));
      x1 = p1;
      x3 = p0;
    }
    // ToUnit(r1 2^32 + r0) = ((word >> 12) + 1/2) 2^-52. The 52-bit integer word >> 12 becomes
    // a double exactly by writing it into the mantissa of 2^52 and subtracting 2^52; the sum
    // and the product by a power of two are exact as in the scalar ToUnit.
    const __m256i word = _mm256_or_si256(_mm256_slli_epi64(x1, 32), _mm256_and_si256(x0, low32));
    const __m256d m = _mm256_sub_pd(
        _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(word, 12), exponent)), two52);
    _mm256_storeu_pd(out + i, _mm256_mul_pd(_mm256_add_pd(m, half), ulp));
  }
  alignas(32) std::uint64_t lanes[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), high_ids);
  high |= lanes[0] | lanes[1] | lanes[2] | lanes[3];
#endif
  for (; i < n; ++i) {
    high |= id[i] >> 48;
    out[i] = Uniform(step, id[i], substep);
  }
  return high == 0;
}

}  // namespace riser::solver
