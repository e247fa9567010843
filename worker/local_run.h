// `riser-worker --case FILE ...`: one case run locally, no server. Reads and validates the case,
// runs its scene, analyses the probe signals, and writes the HDF5 result (and its XDMF file).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace riser::worker {

struct LocalRunOptions {
  std::string case_path;
  std::vector<std::string> overrides;  // --set path=value
  std::optional<std::uint64_t> seed;   // --seed: replaces the case's seed
  int threads = 1;                     // OpenMP threads for the solver
  std::string out_path;                // result HDF5 file
  bool progress = true;                // progress on stderr
  // Riser scene only:
  double checkpoint_every_s = 0;   // --checkpoint-every: wall seconds between checkpoints (0: none)
  std::string checkpoint_path;     // where checkpoints go (default: OUT.checkpoint.h5)
  std::string restart_path;        // --restart: continue from this checkpoint (case read from it)
  std::uint64_t stop_at_step = 0;  // --stop-at-step: checkpoint at this step and stop (0: never)
};

// Runs the case; returns the process exit code (0 done, 2 bad input, 3 the run failed, e.g. it
// diverged: the reason, step and time go to stderr and no result file is left behind).
int RunLocal(const LocalRunOptions& options);

}  // namespace riser::worker
