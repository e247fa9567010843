// The counting-noise floor of a probe against a riser whose parcels are independent: the demo
// riser with collisions and two-way coupling off, so that no parcel feels another, directly or
// through the gas. Labelled "long" (about 10 s on one core): the sanitizer pass skips it.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>
#include <vector>

#include "analysis/statistics.h"
#include "casespec/translate.h"
#include "casespec_test_util.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"

namespace riser::solver {
namespace {

TEST(ProbeCounting, IndependentParcelsHaveTheVarianceOfTheirCountingFloor) {
  // The floor is Poisson (Campbell's theorem on each sample's parcel weights). The riser's inlet
  // injects a fixed number of parcels per step at uniformly random x, so independent parcels
  // crossing a window of lateral weight W(x) are binomial, not Poisson: of the M parcels that
  // sweep the window during a sample, Var = sum g_y^2 (E W^2 - (E W)^2) against the floor sum
  // g_y^2 E W^2, i.e. D = var / floor = 1 - (int W)^2 / (width x int W^2). A window of five cells
  // (dx = 2 mm) with the bilinear deposit has the lateral weight of a trapezoid: 1 over 4 dx and
  // ramps of dx each side, int W = 5 dx, int W^2 = 4 dx + 2 dx / 3, so with the riser's 40 dx,
  // D = 1 - 25 / (40 x 14/3) = 0.866. Each probe's D over N = 666 samples (5 s at 133.12 Hz) of
  // about 16 independent parcels each has a relative standard error of about sqrt(2 / N) =
  // 0.055; the mean over the five heights, 0.025: the test takes 0.866 +- 0.05 (2 sd).
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  auto c = casespec::testing::LoadExample("riser_demo");
  c.mutable_models()->set_collisions(riser::v1::COLLISIONS_NONE);
  c.mutable_models()->set_two_way_coupling(false);
  c.mutable_time()->set_end_s(6.0);
  c.mutable_output()->set_snapshot_interval_s(0);
  const CaseParams p = casespec::ToSolverParams(c);
  RiserSimulation sim(p);
  RiserSampler s(p, sim.fields().grid);
  while (sim.time_s() < p.end_time_s - 1e-12) {
    const double dt = std::min(sim.NextDt(), p.end_time_s - sim.time_s());
    sim.Step(dt);
    s.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), nullptr);
  }
  double sum_d = 0;
  int centre = 0;
  for (const auto& pr : s.probes()) {
    const auto counts = analysis::Summarize(pr.parcels);
    const auto floor = analysis::Summarize(pr.parcels_poisson_var);
    ASSERT_GT(floor.mean, 0) << pr.name;
    const double d = counts.stddev * counts.stddev / floor.mean;
    if (pr.name.rfind("centre_", 0) == 0) {
      EXPECT_GT(counts.mean, 4.0) << pr.name;  // the window saw parcels throughout
      EXPECT_NEAR(d, 0.866, 3 * 0.055) << pr.name;
      sum_d += d;
      ++centre;
    }
  }
  ASSERT_EQ(centre, 5);
  EXPECT_NEAR(sum_d / centre, 0.866, 0.05);
}

}  // namespace
}  // namespace riser::solver
