// Counter-based random numbers (Random123 Philox4x64-10) keyed by (seed, purpose) with counter
// (step, parcel id, draw): every draw is a pure function of those values, so results do not depend
// on thread count, scheduling, or whether the run was restarted (STYLE.md, after HOOMD).
#pragma once

#include <Random123/philox.h>

#include <cmath>
#include <cstdint>

namespace riser::solver {

// Distinct streams so that no two sub-models ever share random numbers.
enum class RngPurpose : std::uint64_t {
  kInflow = 1,            // inflow positions of new parcels
  kCollisionPartner = 2,  // Nanbu / NTC partner selection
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

}  // namespace riser::solver
