// `riser-worker --case FILE ...`: one case run locally, no server. Reads and validates the case,
// runs its scene, analyses the probe signals, and writes the HDF5 result (and its XDMF file).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace riser::worker {

struct LocalRunOptions {
  std::string case_path;
  // Instead of case_path: the case as text (a result's stored case_textproto), named case_source
  // in messages. No overrides apply to it.
  std::string case_text;
  std::string case_source;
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

  // For a host that embeds the run (riser-worker --server); all optional.
  // Called after every step of the riser scene with the step, the simulated time reached and the
  // simulated time to reach.
  std::function<void(std::uint64_t step, double time_s, double end_time_s)> on_step;
  // Polled after every step of the riser scene: once true, the run writes its checkpoint to
  // checkpoint_path after the step it is in and returns RunEnd::kCheckpointed (a graceful stop).
  const std::atomic<bool>* stop_requested = nullptr;
  // Polled after every step of the riser scene: once true, the run returns RunEnd::kAborted at
  // once and writes nothing (the run was cancelled or its lease lost).
  const std::atomic<bool>* abort_requested = nullptr;
};

enum class RunEnd {
  kDone,          // the result file was written
  kCheckpointed,  // stopped at --stop-at-step or on stop_requested; the checkpoint was written
  kAborted,       // abort_requested: nothing written
  kBadInput,      // the case, an override or an option is invalid: nothing run
  kDiverged,      // the solver diverged: no result
  kFailed,        // any other error during the run (I/O, ...): no result
};

struct LocalRunOutcome {
  RunEnd end = RunEnd::kFailed;
  int exit_code = 3;       // what RunLocal returns: 0 done/checkpointed, 2 bad input, 3 otherwise
  std::string message;     // why it did not finish: every error of a bad input, or the failure
  std::uint64_t step = 0;  // riser scene: the step reached (the checkpoint's, when checkpointed)
  double time_s = 0;
};

// Runs the case; returns the process exit code (0 done, 2 bad input, 3 the run failed, e.g. it
// diverged: the reason, step and time go to stderr and no result file is left behind).
int RunLocal(const LocalRunOptions& options);

// The same run, telling how it ended (what RunLocal prints to stderr is also in `message`).
LocalRunOutcome RunLocalCase(const LocalRunOptions& options);

}  // namespace riser::worker
