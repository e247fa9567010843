// Counter-based random numbers (Random123 Philox4x64-10) keyed by (seed, purpose) with counter
// (step, parcel id, draw): every draw is a pure function of those values, so results do not depend
// on thread count, scheduling, or whether the run was restarted (docs/architecture.md, after
// HOOMD).
#pragma once

#include <Random123/philox.h>

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace riser::solver {

// Distinct streams so that no two sub-models ever share random numbers.
enum class RngPurpose : std::uint64_t {
  kInflow = 1,            // inflow positions of new parcels
  kCollisionPartner = 2,  // reserved, unused: the Nanbu partner draws have their own PartnerRng
  kCollisionNormal = 3,   // impact parameter of a collision
  kInitialState = 4,      // initial positions and Maxwellian velocities (box scene)
  kNtcSelection = 5,      // NTC candidate pairs per sub-cell
  kTracking = 6,          // choice of tracked parcels
};

// Four uniform 64-bit words for (seed, purpose, step, id, draw).
class CounterRng {
 public:
  CounterRng(std::uint64_t seed, RngPurpose purpose)
      : key_{{seed, static_cast<std::uint64_t>(purpose)}} {}

  r123::Philox4x64::ctr_type Raw(std::uint64_t step, std::uint64_t id, std::uint64_t draw) const {
    r123::Philox4x64 philox;
    r123::Philox4x64::ctr_type ctr = {{step, id, draw, 0}};
    return philox(ctr, key_);
  }

  // Uniform double in the open interval (0, 1): 52 random bits k, returned as (k + 1/2) 2^-52,
  // so the values lie in [2^-53, 1 - 2^-53], all exactly representable: neither 0 nor 1 is ever
  // returned (log(R) and int(R N) stay finite and in range). With 53 bits the largest value,
  // (2^53 - 1/2) 2^-53, would round to exactly 1.
  static double ToUnit(std::uint64_t word) {
    return (static_cast<double>(word >> 12) + 0.5) * 0x1.0p-52;
  }

  // Four uniforms in (0, 1) for one (step, id, draw).
  void Uniform4(std::uint64_t step, std::uint64_t id, std::uint64_t draw, double out[4]) const {
    const auto r = Raw(step, id, draw);
    for (int k = 0; k < 4; ++k) out[k] = ToUnit(r.v[k]);
  }

  double Uniform(std::uint64_t step, std::uint64_t id, std::uint64_t draw) const {
    return ToUnit(Raw(step, id, draw).v[0]);
  }

  // Two independent standard normals by Box-Muller from one counter.
  void Normal2(std::uint64_t step, std::uint64_t id, std::uint64_t draw, double out[2]) const {
    const auto r = Raw(step, id, draw);
    const double u1 = ToUnit(r.v[0]);
    const double u2 = ToUnit(r.v[1]);
    const double rad = std::sqrt(-2.0 * std::log(u1));
    constexpr double kTwoPi = 6.283185307179586476925286766559;
    out[0] = rad * std::cos(kTwoPi * u2);
    out[1] = rad * std::sin(kTwoPi * u2);
  }

 private:
  r123::Philox4x64::key_type key_;
};

// The partner draw R of the modified Nanbu scheme (collision_nanbu.cpp), one per parcel per
// sub-step, the most frequent draw of a riser step: Random123's Philox4x32-10 keyed by the seed,
// with the 128-bit counter (id bits 0-31, step bits 0-31, sub-step, id bits 32-47 | step bits
// 32-47 << 16), and R = ToUnit(r1 2^32 + r0) from the first two output words.
//
// Why not CounterRng: Philox4x64 needs 64 x 64 -> 128-bit products, which AVX2 lacks, so it runs
// one parcel at a time (about 85 instructions a draw). Philox4x32's 32 x 32 -> 64-bit products
// are AVX2's vpmuludq, so UniformBatch draws four parcels per pass. Philox4x32-10 passes
// TestU01's BigCrush like Philox4x64-10 (Salmon et al., SC'11). Being another function of
// another key, it shares no numbers with the CounterRng streams.
//
// Its counter holds 48 bits of the id and of the step: ids and steps below 2^48 (2.8e14), which
// no run reaches (UniformBatch reports one that does, and its caller stops the run).
class PartnerRng {
 public:
  static constexpr std::uint64_t kLimit = std::uint64_t{1} << 48;  // ids and steps below this

  explicit PartnerRng(std::uint64_t seed)
      : key_{{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)}} {}

  static r123::Philox4x32::ctr_type Counter(std::uint64_t step, std::uint64_t id,
                                            std::uint32_t substep) {
    return {{static_cast<std::uint32_t>(id), static_cast<std::uint32_t>(step), substep,
             static_cast<std::uint32_t>(((id >> 32) & 0xffff) | ((step >> 32) & 0xffff) << 16)}};
  }

  // The reference draw: Random123's philox4x32 (UniformBatch gives its bits).
  double Uniform(std::uint64_t step, std::uint64_t id, std::uint32_t substep) const {
    r123::Philox4x32 philox;
    const auto r = philox(Counter(step, id, substep), key_);
    return CounterRng::ToUnit(std::uint64_t{r.v[1]} << 32 | r.v[0]);
  }

  // out[i] = Uniform(step, id[i], substep) for i < n, bit for bit: in AVX2 four ids per pass (the
  // x86-64 baseline build calls Uniform). False if the step or an id is not below kLimit, whose
  // draws would repeat those of another (id, step); out is then filled all the same.
  bool UniformBatch(std::uint64_t step, std::uint32_t substep, const std::uint64_t* id,
                    std::size_t n, double* out) const;

 private:
  r123::Philox4x32::key_type key_;
};

}  // namespace riser::solver
