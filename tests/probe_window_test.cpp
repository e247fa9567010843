// Probes as instruments (solver/riser_sampler.h): the measuring window, the box-car over the sample
// interval, and the counting-noise (Poisson) floor of the parcels a sample rests on.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "analysis/statistics.h"
#include "casespec/translate.h"
#include "casespec_test_util.h"
#include "sampler_test_util.h"
#include "solver/porosity.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"

namespace riser::solver {
namespace {

using testing::GridOf;
using testing::LatticeParcels;
using testing::Rect;
using testing::SmallCase;

TEST(ProbeWindow, AParcelCrossingAtConstantSpeedGivesAPulseOfWindowHeightOverSpeed) {
  // A window over cells 2..4 x 9..10 (x 4-10 mm, y 90-110 mm). One parcel rises at v = 1 m/s at
  // x = 7 mm, the centre of cell 3: its lateral deposit weight into the window is 1 there, so
  // its window weight integrated over its path is sum_j o_j dy = 2 dy = the window height h, and
  // over time h / v = 0.02 s. The box-car samples hold parcels x T each, so sum_k parcels_k T
  // = h / v; in the slab reading every sample's eps_s is its parcels x R (pi/6) d^3 / (A D).
  CaseParams p = SmallCase();
  p.probes = {Rect("w", 0.007, 0.1, 0.006, 0.02)};
  const Grid g = GridOf(p);
  RiserSampler s(p, g);
  GasFields f(g);
  Parcels parcels;
  parcels.push_back(0.007, 0.05, 0.0, 1.0, 0.0, 1);
  const double dt = 1e-4;
  for (int step = 1; step <= 1000; ++step) {
    parcels.y[0] = 0.05 + step * dt;
    s.AfterStep(step * dt, dt, f, parcels, nullptr);
  }
  const auto& pr = s.probes().front();
  double integral = 0;
  for (double n : pr.parcels) integral += n * 0.01;
  EXPECT_NEAR(integral, 0.02 / 1.0, 1e-9);
  const double per_parcel = 10 * std::numbers::pi / 6 * 1e-12 / (pr.geometry.area_m2 * 0.01);
  for (std::size_t k = 0; k < pr.eps_s.size(); ++k)
    EXPECT_NEAR(pr.eps_s[k], pr.parcels[k] * per_parcel, 1e-15) << k;
  EXPECT_NEAR(pr.geometry.area_m2, 0.006 * 0.02, 1e-15);
  // One parcel: the counting variance of a sample is its weight squared.
  for (std::size_t k = 0; k < pr.parcels.size(); ++k)
    EXPECT_NEAR(pr.parcels_poisson_var[k], pr.parcels[k] * pr.parcels[k], 1e-15);
}

TEST(ProbeWindow, AUniformParcelFieldGivesTheExactWindowMean) {
  // Four parcels per cell on a regular lattice (LatticeParcels: every cell node gets exactly
  // four), so any window holds 4 x (its area / the cell area) parcels: a cell, a rectangle off
  // the cell lines, a disc.
  CaseParams p = SmallCase();
  const Probe cell = testing::CellProbe("cell", 0.0111, 0.1234);
  Probe disc;
  disc.name = "disc";
  disc.x_m = 0.01;
  disc.y_m = 0.1;
  disc.window = ProbeWindow::kDisc;
  disc.radius_m = 0.005;
  p.probes = {cell, Rect("rect", 0.0093, 0.0871, 0.0071, 0.0333), disc};
  const Grid g = GridOf(p);
  RiserSampler s(p, g);
  GasFields f(g);
  const Parcels parcels = LatticeParcels(g, 0.3, 1.0);
  for (int step = 1; step <= 25; ++step) s.AfterStep(step * 1e-3, 1e-3, f, parcels, nullptr);
  const double density = 4.0 / (g.dx() * g.dy());  // parcels per m^2
  for (const auto& pr : s.probes()) {
    ASSERT_EQ(pr.parcels.size(), 3u) << pr.name;  // at 1, 10 and 20 ms
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(pr.parcels[k], density * pr.geometry.area_m2, 1e-12) << pr.name;
      EXPECT_NEAR(pr.vp_x[k], 0.3, 1e-15) << pr.name;
      EXPECT_NEAR(pr.vp_y[k], 1.0, 1e-15) << pr.name;
    }
  }
  EXPECT_NEAR(s.probes()[0].geometry.area_m2, g.dx() * g.dy(), 1e-18);
  EXPECT_NEAR(s.probes()[1].geometry.area_m2, 0.0071 * 0.0333, 1e-15);
  // The disc's cell shares integrate the chords numerically: its area within 1e-5 of pi r^2.
  EXPECT_NEAR(s.probes()[2].geometry.area_m2, std::numbers::pi * 25e-6, 1e-5 * 25e-6 * 3.15);
}

// Parcels moving at random in a small riser, the same trajectories fed to the samplers given.
void RandomWalk(const std::vector<RiserSampler*>& samplers, const std::vector<double>& dts,
                std::uint64_t seed) {
  const CaseParams p = SmallCase();
  const Grid g = GridOf(p);
  GasFields f(g);
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> ux(0, p.width_m), uy(0, p.height_m), vel(-1, 1);
  Parcels parcels;
  for (std::uint64_t k = 0; k < 300; ++k)
    parcels.push_back(ux(gen), uy(gen), vel(gen), vel(gen), 0, k);
  double t = 0;
  for (double dt : dts) {
    for (std::size_t k = 0; k < parcels.size(); ++k) {
      parcels.x[k] = std::clamp(parcels.x[k] + parcels.u[k] * dt, 0.0, p.width_m);
      parcels.y[k] = std::fmod(parcels.y[k] + parcels.v[k] * dt + p.height_m, p.height_m);
    }
    t += dt;
    for (RiserSampler* s : samplers) s->AfterStep(t, dt, f, parcels, nullptr);
  }
}

TEST(ProbeWindow, TheBoxCarEqualsTheTimeWeightedMeanOfThePerStepValues) {
  // Steps of 1, 2 and 0.5 ms in turn; a 10 ms box-car against an instantaneous probe that samples
  // every step (a 1 MHz sample rate: every step ends past the next sample time). Each box-car
  // sample must be sum_m dt_m x_m / sum_m dt_m of the steps since the sample before it.
  CaseParams box = SmallCase();
  box.probes = {Rect("p", 0.01, 0.1, 0.01, 0.03)};
  CaseParams every = box;
  every.sample_rate_hz = 1e6;
  every.probes[0].averaging = ProbeAveraging::kInstantaneous;
  const Grid g = GridOf(box);
  RiserSampler a(box, g), b(every, g);
  std::vector<double> dts;
  for (int k = 0; k < 300; ++k) dts.push_back(k % 3 == 0 ? 1e-3 : (k % 3 == 1 ? 2e-3 : 5e-4));
  RandomWalk({&a, &b}, dts, 7);
  const auto& pa = a.probes()[0];
  const auto& pb = b.probes()[0];
  ASSERT_EQ(pb.parcels.size(), dts.size());
  // Sample k of `a` closes at the first step end >= 10 k ms.
  std::size_t m = 0, k = 0;
  double t = 0;
  while (k < pa.parcels.size()) {
    double sum = 0, w = 0, sum_u = 0;
    do {
      t += dts[m];
      sum += dts[m] * pb.parcels[m];
      sum_u += dts[m] * pb.parcels[m] * pb.vp_x[m];
      w += dts[m];
      ++m;
    } while (t + 1e-12 < 0.01 * static_cast<double>(k));
    EXPECT_NEAR(pa.parcels[k], sum / w, 1e-12) << k;
    if (sum > 0) {
      EXPECT_NEAR(pa.vp_x[k], sum_u / sum, 1e-12) << k;
    }
    ++k;
  }
}

TEST(ProbeWindow, TheSortedSearchFindsTheParcelsTheScanFinds) {
  // A demo riser after 400 steps: the probes read through the DSMC's cell sort and by a scan of
  // every parcel give the same samples (summed in another order: equal to 1e-13 relative).
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  auto c = casespec::testing::LoadExample("riser_demo");
  c.mutable_time()->set_averaging_start_s(0.0);
  const CaseParams p = casespec::ToSolverParams(c);
  RiserSimulation sim(p);
  RiserSampler sorted(p, sim.fields().grid), scanned(p, sim.fields().grid);
  for (int step = 0; step < 400; ++step) {
    const double dt = sim.NextDt();
    sim.Step(dt);
    sorted.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), &sim.dsmc());
    scanned.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), nullptr);
  }
  ASSERT_GT(sorted.samples(), 5u);
  double total = 0;
  for (std::size_t k = 0; k < sorted.probes().size(); ++k) {
    const auto& a = sorted.probes()[k];
    const auto& b = scanned.probes()[k];
    for (std::size_t i = 0; i < a.parcels.size(); ++i) {
      EXPECT_NEAR(a.parcels[i], b.parcels[i], 1e-13 * (1 + b.parcels[i])) << a.name << " " << i;
      EXPECT_NEAR(a.parcels_poisson_var[i], b.parcels_poisson_var[i],
                  1e-13 * (1 + b.parcels_poisson_var[i]));
      total += a.parcels[i];
    }
  }
  EXPECT_GT(total, 10.0);  // the windows saw parcels
}

// Both paths of the window sums: the demo's few thousand parcels (one thread) and, at one real
// particle per parcel, more than RiserSampler::kParallelProbesMinParcels (the probes shared out
// over the threads). The signals must have the same bits on 1 thread and 2.
class ProbeWindowThreads : public ::testing::TestWithParam<double> {};

TEST_P(ProbeWindowThreads, OneAndTwoThreadsGiveTheSameBits) {
  auto c = casespec::testing::LoadExample("riser_demo");
  c.mutable_time()->set_averaging_start_s(0.0);
  c.mutable_parcels()->set_real_per_parcel(GetParam());
  const CaseParams p = casespec::ToSolverParams(c);
  std::size_t parcels = 0;
  std::vector<std::vector<double>> runs[2];
  for (int threads : {1, 2}) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    RiserSimulation sim(p);
    RiserSampler s(p, sim.fields().grid);
    for (int step = 0; step < 150; ++step) {
      const double dt = sim.NextDt();
      sim.Step(dt);
      s.AfterStep(sim.time_s(), dt, sim.fields(), sim.parcels(), &sim.dsmc());
    }
    parcels = sim.parcels().size();
    for (const auto& pr : s.probes())
      for (const auto* v : {&pr.eps_s, &pr.parcels, &pr.parcels_poisson_var, &pr.vp_x, &pr.vp_y})
        runs[threads - 1].push_back(*v);
  }
  if (GetParam() < 2) {
    EXPECT_GE(parcels, RiserSampler::kParallelProbesMinParcels) << "the parallel path is not run";
  } else {
    EXPECT_LT(parcels, RiserSampler::kParallelProbesMinParcels) << "the serial path is not run";
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t k = 0; k < runs[0].size(); ++k) EXPECT_EQ(runs[0][k], runs[1][k]) << k;
}

INSTANTIATE_TEST_SUITE_P(SerialAndParallelWindowSums, ProbeWindowThreads,
                         ::testing::Values(100.0, 1.0));

TEST(ProbeWindow, CountingVarianceOfEpsSIsExactInTheSlabAndMatchesPoissonInTheMonolayer) {
  // Slab: eps_s = c x parcels, so the floor is c^2 x the parcels' Poisson variance.
  const double c = SolidsFractionOfCell(10, 2e-4, 1e-4, DepthModel::kSlab, 0.01);
  EXPECT_NEAR(CountingVarianceOfEpsS(3.0, 3.0, 10, 2e-4, 1e-4, DepthModel::kSlab, 0.01, 0.63),
              c * c * 3.0, 1e-18);
  // Monolayer, whole parcels (variance = mean = 0.7): the exact Poisson variance of
  // eps_s(N) = 0.8574 (N a1)^1.5, summed here independently over N = 0..40.
  const double area = 0.002 * 0.08 / 12;
  double m1 = 0, m2 = 0, pk = std::exp(-0.7);
  for (int n = 0; n <= 40; ++n) {
    if (n > 0) pk *= 0.7 / n;
    const double e = SolidsFractionOfCell(100.0 * n, area, 1e-4, DepthModel::kMonolayer, 0);
    m1 += pk * e;
    m2 += pk * e * e;
  }
  EXPECT_NEAR(CountingVarianceOfEpsS(0.7, 0.7, 100, area, 1e-4, DepthModel::kMonolayer, 0, 0.63),
              m2 - m1 * m1, 1e-9 * (m2 - m1 * m1));
}

}  // namespace
}  // namespace riser::solver
