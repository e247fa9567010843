// A riser run's bits do not depend on the instruction set of the build (x86-64-v3 or x86-64-v4)
// nor on the thread count: the golden hash below is that of the x86-64-v3 build of this code (the
// x86-64-v4 build gives the same), which every build for x86-64-v3 or above must reproduce on 1
// and on 2 threads (docs/determinism.md, "The contract"). The demo riser's first 1000 steps
// exercise the whole coupled step: inflow, drag, rotation, DSMC collisions with g0, walls, the
// void-fraction-weighted LES gas and its pressure solve. A change of the physics or numerics that
// alters a run's bits on purpose must say so and update the constant (RISER_PRINT_GOLDENS=1 prints
// it; docs/determinism.md, "Regenerating the goldens"); an x86-64 baseline build gives other bits
// by design and skips the check, as do sanitizer and non-Release builds, whose code generation
// (Eigen's inlining and vectorisation) gives their own bits.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstdint>
#include <cstdio>
#include <vector>

#include "bits_hash.h"
#include "casespec/translate.h"
#include "casespec_test_util.h"
#include "riser_state_hash.h"
#include "solver/riser_simulation.h"

namespace riser::casespec {
namespace {

namespace sv = riser::solver;

// FNV-1a of the parcels' state and the gas fields after `steps` steps of the demo riser.
std::uint64_t DemoRunHash(int steps, int threads, std::size_t& parcels, std::uint64_t& collisions) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
  sv::RiserSimulation sim(ToSolverParams(testing::LoadExample("riser_demo")));
  for (int s = 0; s < steps; ++s) sim.Step(sim.NextDt());
  parcels = sim.parcels().size();
  collisions = sim.dsmc().totals().parcel_collisions;
  return riser::testing::RiserStateHash(sim);
}

TEST(RunBits, DemoRiserHasTheBitsOfTheAvx2BuildOnOneAndTwoThreads) {
#if !(defined(__AVX2__) && defined(__FMA__))
  GTEST_SKIP() << "x86-64 baseline build: other bits by design";
#endif
  if (!RISER_GOLDEN_BITS_BUILD)
    GTEST_SKIP() << "not a Release build without sanitizers: the golden is of the Release build's "
                    "code generation (tests/CMakeLists.txt)";
  // x86-64-v3 build, 1 thread; the same on 2 threads and in the x86-64-v4 build.
  constexpr std::uint64_t kGolden = 0x1e07b51289847004ULL;
  for (int threads : {1, 2}) {
    std::size_t parcels = 0;
    std::uint64_t collisions = 0;
    const std::uint64_t h = DemoRunHash(1000, threads, parcels, collisions);
    std::printf("%d thread(s): %zu parcels, %llu parcel collisions, hash 0x%016llx\n", threads,
                parcels, static_cast<unsigned long long>(collisions),
                static_cast<unsigned long long>(h));
    EXPECT_GT(parcels, 1000u);
    EXPECT_GT(collisions, 0u);  // the DSMC ran
    char line[96];
    std::snprintf(line, sizeof line,
                  "constexpr std::uint64_t kGolden = 0x%016llxULL;  // %d thread(s)",
                  static_cast<unsigned long long>(h), threads);
    riser::testing::PrintGolden("RunBits.DemoRiserHasTheBitsOfTheAvx2BuildOnOneAndTwoThreads",
                                line);
    EXPECT_EQ(h, kGolden) << threads << " thread(s)";
  }
}

}  // namespace
}  // namespace riser::casespec
