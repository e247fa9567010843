// Wall-clock seconds between two steady_clock readings: the timing fields of a run's result.
#pragma once

#include <chrono>

namespace riser::solver {

inline double Seconds(std::chrono::steady_clock::time_point from,
                      std::chrono::steady_clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

}  // namespace riser::solver
