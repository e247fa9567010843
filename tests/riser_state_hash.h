// FNV-1a of a riser run's state: the parcels' x, y, u, v, omega, the gas fields u, v, p, eps_g,
// mu_t and the clock, in that order (the hash the run-bits golden is of).
#pragma once

#include <cstdint>

#include "bits_hash.h"
#include "solver/riser_simulation.h"

namespace riser::testing {

inline std::uint64_t RiserStateHash(const solver::RiserSimulation& sim) {
  std::uint64_t h = kFnvOffset;
  const auto& p = sim.parcels();
  for (const auto* v : {&p.x, &p.y, &p.u, &p.v, &p.omega}) MixBits(h, v->data(), v->size());
  const auto& f = sim.fields();
  for (const auto* v : {&f.u, &f.v, &f.p, &f.eps_g, &f.mu_t}) MixBits(h, v->data(), v->size());
  const double t = sim.time_s();
  MixBits(h, &t, 1);
  return h;
}

}  // namespace riser::testing
