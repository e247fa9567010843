// Local runs small enough for a test: the demo riser on 16 x 60 cells for 0.3 s, and the cases
// of cases/ by name.
#pragma once

#include <cstdint>
#include <string>

#include "worker/local_run.h"

namespace riser::testing {

inline std::string Case(const std::string& name) {
  return std::string(RISER_SOURCE_DIR) + "/cases/" + name + ".textproto";
}

// The demo riser made small enough for a test: 16 x 60 cells, 0.3 s, sampling from 0.05 s.
inline worker::LocalRunOptions SmallRiser(const std::string& out, int threads, std::uint64_t seed) {
  worker::LocalRunOptions o;
  o.case_path = Case("riser_demo");
  o.overrides = {"grid.nx=16", "grid.ny=60", "time.end_s=0.3", "time.averaging_start_s=0.05",
                 "output.snapshot_interval_s=0.1"};
  o.seed = seed;
  o.threads = threads;
  o.out_path = out;
  o.progress = false;
  return o;
}

}  // namespace riser::testing
