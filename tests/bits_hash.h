// FNV-1a over the bit patterns of doubles: the bits tests' fingerprint of a state (isa_bits_test,
// run_bits_test), the same on every machine.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>

namespace riser::testing {

inline constexpr std::uint64_t kFnvOffset = 1469598103934665603ULL;

// Mixes the n values at x into h, byte by byte of each value's bit pattern.
inline void MixBits(std::uint64_t& h, const double* x, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t b = std::bit_cast<std::uint64_t>(x[i]);
    for (int k = 0; k < 8; ++k) {
      h ^= (b >> (8 * k)) & 0xffU;
      h *= 1099511628211ULL;
    }
  }
}

}  // namespace riser::testing
