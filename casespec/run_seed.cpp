#include "casespec/run_seed.h"

namespace riser::casespec {

std::uint64_t DeriveRunSeed(std::uint64_t base_seed, std::uint32_t seed_index) {
  constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ull;  // 2^64 / golden ratio, odd
  std::uint64_t z = base_seed + (static_cast<std::uint64_t>(seed_index) + 1) * kGolden;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace riser::casespec
