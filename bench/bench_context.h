// What a riser benchmark prints for a reader comparing machines (docs/performance.md): the build's
// instruction-set level, the CPU model and the compiler in Google Benchmark's context (the lines
// before the table, and "context" in --benchmark_format=json), and the process's heap and resident
// bytes, from which the benches derive their bytes-per-parcel counters.
//
// RISER_BUILD_ISA is the build's RISER_ISA_LEVEL (bench/CMakeLists.txt).
#pragma once

#include <malloc.h>

#include <benchmark/benchmark.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#ifndef RISER_BUILD_ISA
#define RISER_BUILD_ISA "compiler default"
#endif

namespace riser::bench {

// The first "model name" of /proc/cpuinfo; "unknown" where there is none.
inline std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) != 0) continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::size_t start = line.find_first_not_of(" \t", colon + 1);
    return start == std::string::npos ? "unknown" : line.substr(start);
  }
  return "unknown";
}

inline std::string CompilerVersion() {
#if defined(__clang__)
  return "clang " __clang_version__;
#elif defined(__GNUC__)
  return "gcc " __VERSION__;
#else
  return "unknown";
#endif
}

// isa_level, cpu_model and compiler into Google Benchmark's context; call before
// RunSpecifiedBenchmarks.
inline void AddBuildContext() {
  const std::string isa = RISER_BUILD_ISA;
  benchmark::AddCustomContext("isa_level", isa.empty() ? "compiler default" : isa);
  benchmark::AddCustomContext("cpu_model", CpuModel());
  benchmark::AddCustomContext("compiler", CompilerVersion());
}

// BENCHMARK_MAIN with the build context.
inline int RunBenchmarks(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  AddBuildContext();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// Bytes in use from glibc's allocator, all arenas: mallinfo2's uordblks (allocated chunks of the
// heaps, their headers included) plus hblkhd (chunks mapped on their own, the large arrays).
inline std::size_t HeapBytes() {
  const struct mallinfo2 mi = mallinfo2();
  return mi.uordblks + mi.hblkhd;
}

// VmRSS of /proc/self/status [bytes]; 0 where it cannot be read.
inline std::size_t RssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;  // "... kB"
  }
  return 0;
}

// Heap and resident bytes at one moment. The free heap is first given back to the system
// (malloc_trim), so that a difference of resident bytes counts live memory rather than pages
// that an earlier case freed and the allocator kept.
struct MemoryMark {
  std::size_t heap = 0;
  std::size_t rss = 0;

  static MemoryMark Now() {
    malloc_trim(0);
    return {HeapBytes(), RssBytes()};
  }
};

// (after - before) / count; 0 for no count. Signed: the process may free more than it allocates.
inline double BytesPer(std::size_t after, std::size_t before, double count) {
  if (!(count > 0)) return 0.0;
  return (static_cast<double>(after) - static_cast<double>(before)) / count;
}

}  // namespace riser::bench
