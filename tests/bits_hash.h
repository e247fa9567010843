// FNV-1a over the bit patterns of doubles: the bits tests' fingerprint of a state (isa_bits_test,
// run_bits_test), the same on every machine. Also the switch that prints the goldens those tests
// compute (docs/determinism.md, "Regenerating the goldens").
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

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

// True when the environment sets RISER_PRINT_GOLDENS=1. The bits tests then print every golden
// they compute as the C++ text to paste in place of the constant; they still compare it with the
// constant in the source, so the switch never turns a failing test into a passing one.
inline bool PrintGoldens() {
  const char* v = std::getenv("RISER_PRINT_GOLDENS");
  return v != nullptr && std::strcmp(v, "1") == 0;
}

// Prints `line` (a C++ initialiser or declaration) under the switch, tagged with the test's name,
// so that `grep '^golden '` collects every golden of a run.
inline void PrintGolden(const char* test, const char* line) {
  if (PrintGoldens()) std::printf("golden %s: %s\n", test, line);
}

}  // namespace riser::testing
