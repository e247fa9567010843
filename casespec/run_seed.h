// The seed of one run of an ensemble, derived from the ensemble's base seed and the run's seed
// index alone: never from the ensemble's size, its sweep, or the order in which workers lease runs,
// so any single run can be reproduced on its own with `riser-worker --seed`.
#pragma once

#include <cstdint>

namespace riser::casespec {

// The (seed_index + 1)-th output of Steele, Lea and Flood's SplitMix64 generator started at
// base_seed: z = base_seed + (seed_index + 1) * 0x9E3779B97F4A7C15 (mod 2^64), then the SplitMix64
// finaliser (two xor-shift-multiply rounds and a final xor-shift, Stafford's "Mix13" constants).
// Because the increment is odd, the states for distinct indices are distinct mod 2^64, and the
// finaliser is a bijection of 64-bit words, so two indices of one base seed never share a seed.
// Index 0 does not return base_seed (it is the generator's first output, not its state), so an
// ensemble's runs are decorrelated from a single run started with the base seed itself.
std::uint64_t DeriveRunSeed(std::uint64_t base_seed, std::uint32_t seed_index);

}  // namespace riser::casespec
