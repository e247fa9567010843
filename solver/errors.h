// Errors that stop a run. A run that goes numerically wrong throws DivergenceError with what
// diverged, at which step and time, before anything non-finite can reach a result.
#pragma once

#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

namespace riser::solver {

class DivergenceError : public std::runtime_error {
 public:
  DivergenceError(const std::string& what_diverged, std::uint64_t step, double time_s)
      : std::runtime_error(Format(what_diverged, step, time_s)),
        reason_(what_diverged),
        step_(step),
        time_s_(time_s) {}
  const std::string& reason() const { return reason_; }
  std::uint64_t step() const { return step_; }
  double time_s() const { return time_s_; }

 private:
  static std::string Format(const std::string& r, std::uint64_t step, double t) {
    std::ostringstream os;
    os.precision(9);
    os << "run diverged at step " << step << " (t = " << t << " s): " << r;
    return os.str();
  }
  std::string reason_;
  std::uint64_t step_;
  double time_s_;
};

}  // namespace riser::solver
