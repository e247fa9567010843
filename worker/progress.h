// Progress of a run on stderr: simulated time, steps per second and the estimated time left; a
// redrawn bar on a terminal, plain lines (at most one per `line_interval_s`) otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace riser::worker {

class ProgressReporter {
 public:
  // end_time_s: the simulated time the run goes to; out: where to print (stderr by default).
  ProgressReporter(std::string label, double end_time_s, std::FILE* out = stderr,
                   double line_interval_s = 5.0);

  // Reports the state after `step` steps at simulated time t_s; prints when due.
  void Update(std::uint64_t step, double t_s);
  // Final line with the totals.
  void Finish(std::uint64_t step, double t_s);

  // The text of one progress line (also used for the bar), for tests.
  static std::string FormatLine(const std::string& label, double t_s, double end_s,
                                double steps_per_s, double eta_s, int bar_width);

 private:
  std::string label_;
  double end_time_s_;
  std::FILE* out_;
  bool tty_;
  double line_interval_s_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace riser::worker
