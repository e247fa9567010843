#include "worker/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace riser::worker {

ProgressReporter::ProgressReporter(std::string label, double end_time_s, std::FILE* out,
                                   double line_interval_s)
    : label_(std::move(label)),
      end_time_s_(end_time_s),
      out_(out),
      tty_(isatty(fileno(out)) != 0),
      line_interval_s_(line_interval_s),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

std::string ProgressReporter::FormatLine(const std::string& label, double t_s, double end_s,
                                         double steps_per_s, double eta_s, int bar_width) {
  const double frac = end_s > 0 ? std::clamp(t_s / end_s, 0.0, 1.0) : 0.0;
  std::string bar;
  if (bar_width > 0) {
    const int filled = static_cast<int>(std::lround(frac * bar_width));
    // Appended piece by piece: "[" + std::string(...) trips GCC 12's -Wrestrict false positive
    // in basic_string::insert (GCC PR 105329) in some builds.
    bar.reserve(static_cast<std::size_t>(bar_width) + 3);
    bar.push_back('[');
    bar.append(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(bar_width - filled), '.');
    bar.append("] ");
  }
  char eta[32];
  if (std::isfinite(eta_s) && eta_s >= 0) {
    const long s = std::lround(eta_s);
    std::snprintf(eta, sizeof eta, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(eta, sizeof eta, "?");
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s %s%5.1f%%  t = %.4g / %.4g s  %.3g steps/s  eta %s",
                label.c_str(), bar.c_str(), 100.0 * frac, t_s, end_s, steps_per_s, eta);
  return buf;
}

void ProgressReporter::Update(std::uint64_t step, double t_s) {
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (since < (tty_ ? 0.2 : line_interval_s_)) return;
  last_print_ = now;
  const double wall = std::chrono::duration<double>(now - start_).count();
  const double rate = wall > 0 ? step / wall : 0.0;
  const double eta = t_s > 0 ? wall * (end_time_s_ - t_s) / t_s : NAN;
  const std::string line = FormatLine(label_, t_s, end_time_s_, rate, eta, tty_ ? 30 : 0);
  if (tty_) {
    std::fprintf(out_, "\r%s\033[K", line.c_str());
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
}

void ProgressReporter::Finish(std::uint64_t step, double t_s) {
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string line =
      FormatLine(label_, t_s, end_time_s_, wall > 0 ? step / wall : 0.0, 0.0, tty_ ? 30 : 0);
  std::fprintf(out_, tty_ ? "\r%s\033[K\n" : "%s\n", line.c_str());
  std::fprintf(out_, "%s done: %llu steps in %.3f s wall\n", label_.c_str(),
               static_cast<unsigned long long>(step), wall);
  std::fflush(out_);
}

}  // namespace riser::worker
