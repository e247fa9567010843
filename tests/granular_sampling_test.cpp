// The granular temperature and the collision frequency a riser run reports (solver/riser_sampler.h,
// the paper's Figs. 11-13): Eq. (32) at a point over time against the per-cell one, and the
// collision bins on the eps_s the DSMC evaluated Eq. (2)-(3) with.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "casespec/translate.h"
#include "casespec_test_util.h"
#include "sampler_test_util.h"
#include "solver/porosity.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"

namespace riser::solver {
namespace {

double Sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST(GranularSampling,
     PointTemperatureOfEq32KeepsTheMeanVelocityChangeInTimeThatTheCellOneRemoves) {
  // Four parcels per cell on a regular lattice (every window holds the same parcels at every
  // step), all with u = +a, v = b1 for the first 10 ms and u = -a, v = b2 for the next 10 ms, in
  // steps of 1 ms. At 100 Hz from t = 0 the samples close at 1, 10 and 20 ms, so the record
  // weighs both halves alike (10 steps each). The histograms at a point over time are then two
  // spikes of equal weight: mean u = 0, sigma_u = a; mean v = (b1 + b2) / 2, sigma_v = |b1 - b2|
  // / 2, and Eq. (32) gives theta = sigma_v^2 / 3 + 2 sigma_u^2 / 3. With a = 0.3, b1 = 1,
  // b2 = 2 m/s: 0.25 / 3 + 2 x 0.09 / 3 = 0.143333 m^2/s^2. Every cell's parcels move alike at
  // each instant, so the per-cell theta is exactly 0.
  CaseParams p = testing::SmallCase();
  p.probes = {testing::Rect("rect", 0.0093, 0.0871, 0.0071, 0.0333),
              testing::CellProbe("cell", 0.0111, 0.1234)};
  const Grid g = testing::GridOf(p);
  RiserSampler s(p, g);
  GasFields f(g);
  Parcels parcels = testing::LatticeParcels(g, 0.3, 1.0);
  for (int step = 1; step <= 20; ++step) {
    const bool second = step > 10;
    for (std::size_t k = 0; k < parcels.size(); ++k) {
      parcels.u[k] = second ? -0.3 : 0.3;
      parcels.v[k] = second ? 2.0 : 1.0;
    }
    s.AfterStep(step * 1e-3, 1e-3, f, parcels, nullptr);
  }
  ASSERT_EQ(s.samples(), 3u);
  for (const auto& pr : s.probes()) {
    const PointTemperature t = PointGranularTemperature(pr.record);
    EXPECT_NEAR(t.mean_u, 0.0, 1e-13) << pr.name;
    EXPECT_NEAR(t.mean_v, 1.5, 1e-13) << pr.name;
    EXPECT_NEAR(t.sigma_u, 0.3, 1e-12) << pr.name;
    EXPECT_NEAR(t.sigma_v, 0.5, 1e-12) << pr.name;
    EXPECT_NEAR(t.theta, 0.25 / 3 + 2 * 0.09 / 3, 1e-12) << pr.name;
  }
  const EpsBinned& cells = s.granular_temperature();
  EXPECT_GT(Sum(cells.count), 0.0);
  EXPECT_NEAR(Sum(cells.sum), 0.0, 1e-20);
  // No parcel seen: no moments, and every part of Eq. (32) reads 0, not NaN.
  const PointTemperature none = PointGranularTemperature({});
  EXPECT_EQ(none.theta, 0.0);
  EXPECT_EQ(none.sigma_v, 0.0);
  EXPECT_EQ(s.point_moments_since_s(), 0.0);
}

TEST(GranularSampling, CollisionBinsOnTheDsmcEpsKeepEveryCellSampleAndLieOnItsCountFractions) {
  // The demo riser (100 real particles per parcel, monolayer Eq. 29), sampled from 20 ms on.
  // Binning the same cell-samples on the DSMC's eps_s instead of the gas field's moves them
  // between bins but keeps every one: the counts and the sums of the per-particle collision
  // frequencies (with g0 and with g0 = 1) and of theta over all bins are equal to rounding.
  // The DSMC's eps_s of a cell is that of its parcel count N, so every non-empty bin on it holds
  // eps_s(N) = SolidsFractionOfCell(100 N, dx dy) for some N >= 2; the gas field's bins do not
  // have to (the deposit spreads each parcel over four nodes).
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  auto c = casespec::testing::LoadExample("riser_demo");
  c.mutable_time()->set_averaging_start_s(0.02);
  c.mutable_output()->set_snapshot_interval_s(0);
  const CaseParams p = casespec::ToSolverParams(c);
  RiserSimulation sim(p);
  RiserSampler s(p, sim.fields().grid);
  for (int step = 0; step < 1500; ++step) {
    const double dt = sim.NextDt();
    sim.Step(dt);
    s.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), &sim.dsmc());
  }
  ASSERT_GT(s.samples(), 10u);
  const auto pairs = {
      std::pair{&s.collision_frequency(), &s.collision_frequency_dsmc_eps()},
      std::pair{&s.collision_frequency_g0_one(), &s.collision_frequency_g0_one_dsmc_eps()},
      std::pair{&s.granular_temperature(), &s.granular_temperature_dsmc_eps()}};
  for (const auto& [field, dsmc] : pairs) {
    EXPECT_EQ(Sum(field->count), Sum(dsmc->count));
    EXPECT_NEAR(Sum(field->sum), Sum(dsmc->sum), 1e-12 * std::abs(Sum(field->sum)));
  }
  EXPECT_GT(Sum(s.collision_frequency().sum), 0.0) << "no collisions to bin";
  const Grid& g = sim.fields().grid;
  std::vector<double> by_count;
  for (int n = 2; n < 2000; ++n) {
    by_count.push_back(SolidsFractionOfCell(n * p.real_per_parcel, g.dx() * g.dy(), p.d_p,
                                            p.depth_model, p.depth_m));
  }
  const EpsBinned& d = s.collision_frequency_dsmc_eps();
  const std::size_t bins = d.count.size();
  int moved = 0;
  for (std::size_t k = 0; k < bins; ++k) {
    const double lo = d.edges[k], hi = k + 1 == bins ? 1e300 : d.edges[k + 1];
    const bool on_count =
        std::any_of(by_count.begin(), by_count.end(), [&](double e) { return e >= lo && e < hi; });
    if (d.count[k] > 0) {
      EXPECT_TRUE(on_count) << "bin " << lo << " - " << hi;
    }
    if (d.count[k] != s.collision_frequency().count[k]) ++moved;
  }
  EXPECT_GT(moved, 0) << "the two binnings agree everywhere: the test cannot tell them apart";
}

}  // namespace
}  // namespace riser::solver
