// `riser reproduce FILE.h5`: re-runs what a riser result or ensemble average was made from, using
// only what the file stores (the case text with its seed, the solver version, the build's
// instruction-set level), and compares the new file with the stored one bit for bit.
#pragma once

#include <iosfwd>
#include <string>

namespace riser::worker {

// Exit codes of Reproduce.
inline constexpr int kReproduceIdentical = 0;
inline constexpr int kReproduceDiffers = 1;
inline constexpr int kReproduceRefused = 2;  // not a riser result, another solver version, ...
inline constexpr int kReproduceFailed = 3;   // the re-run itself failed

struct ReproduceOptions {
  std::string path;      // the stored result (or ensemble average)
  int threads = 1;       // OpenMP threads of each re-run
  int jobs = 1;          // an ensemble's members re-run at once
  std::string out_path;  // the re-run's result (kept); empty: a temporary file, removed after
  bool progress = true;  // the re-run's progress on stderr
};

// Re-runs and compares; prints what was stored, what was run and the verdict to `out`, reasons
// to `err`. Returns one of the exit codes above.
int Reproduce(const ReproduceOptions& options, std::ostream& out, std::ostream& err);

// Whether results of builds at the two instruction-set levels (build_isa attributes) share their
// bits: equal levels, or both x86-64-v3 / x86-64-v4 (docs/determinism.md).
bool SameBitsAcrossLevels(const std::string& a, const std::string& b);

}  // namespace riser::worker
