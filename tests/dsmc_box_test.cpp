// DSMC collisions in the periodic box scene (solver/scene_box.h) against kinetic theory:
// collision rate, conservation, Haff's law of homogeneous cooling, the radial distribution
// function, the sub-cycling guard, thread invariance, and equipartition of rough spheres.
// Expected numbers are derived in solver-independent helpers (dsmc_test_box.h) or beside them.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "solver/porosity.h"
#include "solver/radial_distribution.h"
#include "solver/scene_box.h"
#include "tests/dsmc_test_box.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {

// Test names "Schemes/DsmcScheme.<Test>/Nanbu" print the scheme, not its bytes.
void PrintTo(CollisionScheme s, std::ostream* os) {
  *os << (s == CollisionScheme::kNtc ? "NTC" : "Nanbu");
}

namespace {

using testing::BoxCase;
using testing::CollisionFrequency;
using testing::ExpectedPartnerDensityG0;
using testing::HaffTau;
using testing::HaffTheta;
using testing::kD;
using testing::kTheta0;
using testing::MeanFreePath;

const char* Name(CollisionScheme s) { return s == CollisionScheme::kNtc ? "NTC" : "Nanbu"; }

struct RateRun {
  double measured = 0;  // parcel collisions counted
  double expected = 0;  // sum over steps of M nu(theta_step) dt
  double parcel_collisions = 0;
  double energy0 = 0, energy1 = 0;  // sum (u^2 + v^2) / 2 before and after
  double px0 = 0, px1 = 0;          // sum u before and after
  std::size_t parcels = 0;
};

double EnergySum(const Parcels& p) {
  double s = 0;
  for (std::size_t k = 0; k < p.size(); ++k) s += 0.5 * (p.u[k] * p.u[k] + p.v[k] * p.v[k]);
  return s;
}
double MomentumX(const Parcels& p) {
  double s = 0;
  for (double u : p.u) s += u;
  return s;
}

// Runs `steps` steps with nu0 dt = p_step and counts collisions against the expectation.
RateRun MeasureRate(const CaseParams& p, int steps, double p_step) {
  BoxCooling box(p);
  RateRun r;
  r.parcels = box.parcels().size();
  const double n_eff = ExpectedPartnerDensityG0(p, r.parcels);
  const double dt = p_step / CollisionFrequency(n_eff, kTheta0);
  r.energy0 = EnergySum(box.parcels());
  r.px0 = MomentumX(box.parcels());
  for (int s = 0; s < steps; ++s) {
    const double theta = GranularTemperature(box.parcels());
    r.expected += static_cast<double>(r.parcels) * CollisionFrequency(n_eff, theta) * dt;
    box.Step(dt);
  }
  r.measured = static_cast<double>(box.dsmc().totals().parcel_collisions);
  r.energy1 = EnergySum(box.parcels());
  r.px1 = MomentumX(box.parcels());
  return r;
}

class DsmcScheme : public ::testing::TestWithParam<CollisionScheme> {};

TEST_P(DsmcScheme, ElasticCollisionRateMatchesKineticTheory) {
  // eps_s = 0.05 without g0, cells of half a mean free path, 40 parcels per cell in 2 x 2
  // sub-cells (groups of 10): per-parcel rate n (M - 1)/M pi d^2 sqrt(pi theta)
  // (dsmc_test_box.h), counted over 60 steps of nu dt = 0.05: about 1.2e5 parcel collisions,
  // Poisson sd 0.3%; tolerance 3%. (The printed one-sided Nanbu update, without the group
  // conservation step of docs/dsmc.md, was low here by O(1/N_p): -2.5% with groups of 5, -1% with
  // groups of 10; with the step: 0.995 with groups of 10.)
  const CaseParams p =
      BoxCase(0.05, 32, 32, 0.5 * MeanFreePath(0.05, 1.0), 40, 2, GetParam(), false, 1.0);
  const RateRun r = MeasureRate(p, 60, 0.05);
  std::printf("[%s] rate measured/expected = %.5f (%g collisions)\n", Name(GetParam()),
              r.measured / r.expected, r.measured);
  EXPECT_NEAR(r.measured / r.expected, 1.0, 0.03);
}

TEST_P(DsmcScheme, ElasticFrictionlessBoxConservesEnergy) {
  const CaseParams p =
      BoxCase(0.05, 32, 32, 0.5 * MeanFreePath(0.05, 1.0), 20, 2, GetParam(), false, 1.0);
  const RateRun r = MeasureRate(p, 60, 0.05);
  const double rel = (r.energy1 - r.energy0) / r.energy0;
  if (GetParam() == CollisionScheme::kNtc) {
    // Each pair collision conserves energy and momentum to rounding (about 1e-16 per event).
    std::printf("[NTC] relative energy change %.3e, momentum change %.3e\n", rel, r.px1 - r.px0);
    EXPECT_LT(std::fabs(rel), 1e-11);
    EXPECT_LT(std::fabs(r.px1 - r.px0), 1e-10);
  } else {
    // With the group conservation step (the default) Nanbu conserves energy per group to rounding,
    // far inside this bound; the bound is that of the printed one-sided scheme, whose energy is a
    // martingale. It changes one parcel per collision: dE_i/m = -(V . n)(g . n) for an elastic
    // smooth collision (V the pair's centre-of-mass velocity). V ~ N(0, theta/2) per component is
    // independent of g and n, so E[dE_i] = 0 and Var = (theta/2) <g_n^2> = (theta/2)(4 theta)
    // = 2 theta^2 (m = 1; <g_n^2> = 4 theta as in Haff's derivation). After C parcel
    // collisions the total E = M theta performs a random walk of sd sqrt(2 C) theta, i.e. a
    // relative sd sqrt(2 C) / M. Bound: 4 sd.
    const double bound = 4.0 * std::sqrt(2.0 * r.measured) / static_cast<double>(r.parcels);
    std::printf("[Nanbu] relative energy change %.3e, 4-sigma bound %.3e\n", rel, bound);
    EXPECT_LT(std::fabs(rel), bound);
  }
}

TEST_P(DsmcScheme, HomogeneousCoolingFollowsHaff) {
  // eps_s = 0.05 with g0, e = 0.8, smooth. Cells of half a mean free path l = 1/(n pi d^2 g0)
  // (parcels change group between collisions), 2 x 2 sub-cells, 80 parcels per cell,
  // 16 x 16 cells (M = 20480): the box is 8 l, below the size at which the homogeneous cooling
  // state turns unstable (clusters, shear modes). nu0 dt = 0.05, run to t = 2 tau (1/9).
  const double eps = 0.05;
  const double ell = MeanFreePath(eps, RadialDistributionG0(eps, 0.63));
  const CaseParams p = BoxCase(eps, 16, 16, 0.5 * ell, 80, 2, GetParam(), true, 0.8);
  BoxCooling box(p);
  const std::size_t m = box.parcels().size();
  const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, m), kTheta0);
  const double tau = HaffTau(0.8, nu0);
  const double dt = 0.05 / nu0;
  const int steps = static_cast<int>(std::lround(2.0 * tau / dt));
  double worst_theta = 0, worst_coll = 0;
  for (int s = 1; s <= steps; ++s) {
    box.Step(dt);
    if (s % 20 != 0 && s != steps) continue;
    const double t = box.time_s();
    const double th = GranularTemperature(box.parcels());
    const double coll = static_cast<double>(box.dsmc().totals().parcel_collisions) / m;
    const double coll_haff = nu0 * tau * std::log1p(t / tau);
    worst_theta = std::max(worst_theta, std::fabs(th / HaffTheta(t, tau) - 1.0));
    worst_coll = std::max(worst_coll, std::fabs(coll / coll_haff - 1.0));
  }
  std::printf(
      "[%s] Haff: max |theta/theta_Haff - 1| = %.4f, max |N_coll/N_Haff - 1| = %.4f, "
      "theta(2 tau)/theta0 = %.4f (Haff 0.1111)\n",
      Name(GetParam()), worst_theta, worst_coll, GranularTemperature(box.parcels()));
  EXPECT_LT(worst_theta, 0.05);
  EXPECT_LT(worst_coll, 0.05);
}

TEST_P(DsmcScheme, RadialDistributionRaisesRateByG0) {
  // Same box with g0 on and off (4 x 4 cells of half the mean free path with g0), 800 parcels
  // per cell. Each run's count is compared with its own expectation (measured / expected within
  // 3%), and the rise of the effective collision density, (measured / expected) n_eff, between
  // the two with g0(eps_s) of Eq. (3): g0(0.05) = 1.7536, g0(0.2) = 3.1464, g0(0.4) = 7.1168.
  // The binomial expectation differs from g0(eps_s) by the cell-count fluctuations,
  // about 2 (d ln g0 / d ln eps) / N_c = 0.5% at eps_s = 0.4 with N_c = 800 (4% with N_c = 200);
  // both are printed and checked.
  for (double eps : {0.05, 0.2, 0.4}) {
    const double g0 = RadialDistributionG0(eps, 0.63);
    CaseParams on = BoxCase(eps, 4, 4, 0.5 * MeanFreePath(eps, g0), 800, 2, GetParam(), true, 1.0);
    CaseParams off = on;
    off.models.radial_distribution = false;
    const RateRun a = MeasureRate(on, 40, 0.05);
    const RateRun b = MeasureRate(off, 40, 0.05);  // nu0 dt = 0.05 of its own (longer) dt
    const double n_on = ExpectedPartnerDensityG0(on, a.parcels);
    const double n_off = ExpectedPartnerDensityG0(off, b.parcels);
    const double rise = (a.measured / a.expected * n_on) / (b.measured / b.expected * n_off);
    std::printf(
        "[%s] eps %.2f: rate(g0)/rate(g0=1) = %.4f, g0 = %.4f, binomial expectation "
        "%.4f; measured/expected on %.4f off %.4f\n",
        Name(GetParam()), eps, rise, g0, n_on / n_off, a.measured / a.expected,
        b.measured / b.expected);
    EXPECT_NEAR(rise / g0, 1.0, 0.03);
    EXPECT_NEAR(rise / (n_on / n_off), 1.0, 0.03);
    EXPECT_NEAR(a.measured / a.expected, 1.0, 0.03);
    EXPECT_NEAR(b.measured / b.expected, 1.0, 0.03);
  }
}

TEST_P(DsmcScheme, SubCyclingHoldsBoundAndCoolingStaysOnHaff) {
  // eps_s = 0.5 (g0 = 13.5), e = 0.95, nu0 dt = 1.5: without the guard P_i would exceed 1.
  // 800 parcels per cell (M = 51200: Nanbu's energy random walk makes theta fluctuate by ~2%
  // at M = 25600), 2 x 2 sub-cells, cells of a quarter mean free path: the box is 2 l.
  // (Dense inelastic boxes of 4-8 l cluster: with Nanbu, whose one-sided updates do not conserve
  // a group's momentum, the cell-count variance grows to 2-100 x the binomial one and the steep
  // g0 raises the rate; NTC stays homogeneous there. Haff's law holds only below that size.)
  // Run to t = 2 tau.
  const double eps = 0.5;
  const double e = 0.95;
  const double ell = MeanFreePath(eps, RadialDistributionG0(eps, 0.63));
  const CaseParams p = BoxCase(eps, 8, 8, 0.25 * ell, 800, 2, GetParam(), true, e);
  BoxCooling box(p);
  const std::size_t m = box.parcels().size();
  const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, m), kTheta0);
  const double tau = HaffTau(e, nu0);
  const double dt = 1.5 / nu0;
  const int steps = static_cast<int>(std::lround(2.0 * tau / dt));
  double worst = 0;
  for (int s = 1; s <= steps; ++s) {
    box.Step(dt);
    const double t = box.time_s();
    const double dev = GranularTemperature(box.parcels()) / HaffTheta(t, tau) - 1;
    worst = std::max(worst, std::fabs(dev));
  }
  const DsmcTotals& tot = box.dsmc().totals();
  std::printf(
      "[%s] dense: %d steps, sub-cycled %llu of %llu cell-steps, max sub-steps %llu, "
      "max bound on P_i %.3f, g0 clamped %llu, NTC bound exceeded %llu, max |theta/theta_Haff - 1| "
      "= %.4f\n",
      Name(GetParam()), steps, static_cast<unsigned long long>(tot.subcycled_cell_steps),
      static_cast<unsigned long long>(tot.active_cell_steps),
      static_cast<unsigned long long>(tot.max_substeps), tot.max_guard_probability,
      static_cast<unsigned long long>(tot.g0_clamped_cell_steps),
      static_cast<unsigned long long>(tot.ntc_bound_exceeded), worst);
  EXPECT_GT(tot.subcycled_cell_steps, 0u);
  EXPECT_LE(tot.max_guard_probability, 0.5);
  EXPECT_LT(worst, 0.05);
}

INSTANTIATE_TEST_SUITE_P(Schemes, DsmcScheme,
                         ::testing::Values(CollisionScheme::kModifiedNanbu, CollisionScheme::kNtc),
                         [](const auto& param_info) {
                           return std::string(Name(param_info.param));
                         });

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(Dsmc, SameSeedSameBitsOnOneAndTwoThreads) {
#ifdef _OPENMP
  // Table 1 collision parameters (e 0.9, mu_f 0.1, beta0 0.3), rotation and g0 on, a guard that
  // triggers (nu0 dt = 0.5), both schemes and both sort modes.
  for (CollisionScheme scheme : {CollisionScheme::kModifiedNanbu, CollisionScheme::kNtc}) {
    for (SortMode mode : {SortMode::kPermuteParcels, SortMode::kIndexOnly}) {
      CaseParams p = BoxCase(0.1, 16, 16, 1e-3, 40, 2, scheme, true, 0.9);
      p.mu_f = 0.1;
      p.beta0 = 0.3;
      DsmcSettings set;
      set.sort_mode = mode;
      const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, 10240), kTheta0);
      Parcels out[2];
      DsmcTotals tot[2];
      for (int t = 0; t < 2; ++t) {
        omp_set_num_threads(t + 1);
        BoxCooling box(p, set);
        for (int s = 0; s < 20; ++s) box.Step(0.5 / nu0);
        out[t] = box.parcels();
        tot[t] = box.dsmc().totals();
      }
      EXPECT_TRUE(SameBits(out[0].x, out[1].x));
      EXPECT_TRUE(SameBits(out[0].u, out[1].u));
      EXPECT_TRUE(SameBits(out[0].v, out[1].v));
      EXPECT_TRUE(SameBits(out[0].omega, out[1].omega));
      EXPECT_EQ(out[0].id, out[1].id);
      EXPECT_EQ(tot[0].parcel_collisions, tot[1].parcel_collisions);
      EXPECT_EQ(tot[0].subcycled_cell_steps, tot[1].subcycled_cell_steps);
      EXPECT_GT(tot[0].sliding, 0u);
      EXPECT_GT(tot[0].sticking, 0u);
    }
  }
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(Dsmc, BothSortModesGiveEveryParcelTheSameFirstStep) {
  // From the same initial arrays both sort modes visit each cell's parcels in the same slot order
  // (a stable sort of the same order), so the first step must give every parcel the same
  // velocity and spin, bit for bit: the permuted mode reads the parcels (and Nanbu's first
  // partner draws) in place, the index mode through the order array. nu0 dt = 0.5 makes the
  // guard sub-cycle, so the draws of later sub-steps are covered too.
  for (CollisionScheme scheme : {CollisionScheme::kModifiedNanbu, CollisionScheme::kNtc}) {
    CaseParams p = BoxCase(0.1, 16, 16, 1e-3, 40, 2, scheme, true, 0.9);
    p.mu_f = 0.1;
    p.beta0 = 0.3;
    const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, 10240), kTheta0);
    std::map<std::uint64_t, std::array<double, 3>> by_id[2];
    DsmcTotals tot[2];
    for (int m = 0; m < 2; ++m) {
      DsmcSettings set;
      set.sort_mode = m == 0 ? SortMode::kPermuteParcels : SortMode::kIndexOnly;
      BoxCooling box(p, set);
      box.Step(0.5 / nu0);
      const Parcels& q = box.parcels();
      for (std::size_t k = 0; k < q.size(); ++k) by_id[m][q.id[k]] = {q.u[k], q.v[k], q.omega[k]};
      tot[m] = box.dsmc().totals();
    }
    EXPECT_GT(tot[0].parcel_collisions, 0u);
    EXPECT_GT(tot[0].subcycled_cell_steps, 0u);
    EXPECT_EQ(tot[0].parcel_collisions, tot[1].parcel_collisions);
    ASSERT_EQ(by_id[0].size(), by_id[1].size());
    for (const auto& [id, state] : by_id[0]) {
      const auto it = by_id[1].find(id);
      ASSERT_NE(it, by_id[1].end());
      ASSERT_EQ(std::memcmp(state.data(), it->second.data(), sizeof(state)), 0) << "id " << id;
    }
  }
}

TEST(Dsmc, PartnerCounterBeyondItsRangeStopsTheStepNamingTheRule) {
  // The Nanbu partner generator's counter holds 48 bits of the parcel id and of the step
  // (PartnerRng): an id or a step of 2^48 would repeat the draws of another parcel or step, so
  // the step stops with a range_error that says so, before any parcel changes.
  const CaseParams p = BoxCase(0.1, 8, 8, 1e-3, 40, 2, CollisionScheme::kModifiedNanbu, true, 0.9);
  const Grid grid = BoxGrid(p);
  const double dt = 0.1 / CollisionFrequency(ExpectedPartnerDensityG0(p, 2560), kTheta0);
  for (int which = 0; which < 2; ++which) {
    Parcels a = InitBoxParcels(p);
    std::uint64_t step = 3;
    if (which == 0) {
      a.id[17] = PartnerRng::kLimit;
    } else {
      step = PartnerRng::kLimit;
    }
    const Parcels before = a;
    DsmcCollisions d(p, grid);
    try {
      d.Step(a, dt, step);
      ADD_FAILURE() << "no error for " << (which == 0 ? "id" : "step") << " 2^48";
    } catch (const std::range_error& e) {
      EXPECT_NE(std::string(e.what()).find("not below 2^48"), std::string::npos) << e.what();
    }
    // Sorted in place, but no parcel's velocity changed.
    std::map<std::uint64_t, std::array<double, 2>> was;
    for (std::size_t k = 0; k < before.size(); ++k) was[before.id[k]] = {before.u[k], before.v[k]};
    ASSERT_EQ(a.size(), before.size());
    for (std::size_t k = 0; k < a.size(); ++k) {
      const std::array<double, 2> now = {a.u[k], a.v[k]};
      ASSERT_EQ(std::memcmp(now.data(), was.at(a.id[k]).data(), sizeof(now)), 0);
    }
  }
}

TEST(Dsmc, RoughElasticSpheresReachEquipartition) {
  // e = 1, beta0 = 1, large mu_f (always sticking): the tangential contact velocity reverses
  // and energy is conserved (NTC: exactly), exchanged between translation (2 in-plane degrees
  // of freedom) and spin (1). Equipartition m <u^2> = I <w^2>: theta = theta_rot; with
  // E / (M m) = theta + theta_rot / 2 = theta0 both end at 2 theta0 / 3.
  CaseParams p = BoxCase(0.05, 16, 16, 1e-3, 40, 2, CollisionScheme::kNtc, false, 1.0);
  p.mu_f = 1e3;
  p.beta0 = 1.0;
  BoxCooling box(p);
  const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, box.parcels().size()), kTheta0);
  for (int s = 0; s < 300; ++s) box.Step(0.1 / nu0);  // 30 collisions per parcel
  const BoxCoolingSample smp = box.Sample();
  std::printf("[NTC] rough: theta %.4f theta_rot %.4f (2/3 each), energy %.12f\n", smp.theta,
              smp.theta_rot, smp.theta + 0.5 * smp.theta_rot);
  EXPECT_NEAR(smp.theta, 2.0 / 3.0, 0.02);
  EXPECT_NEAR(smp.theta_rot, 2.0 / 3.0, 0.03);
  EXPECT_NEAR(smp.theta + 0.5 * smp.theta_rot, 1.0, 1e-9);
}

TEST(Dsmc, MonolayerReadingUsesItsNumberDensity) {
  // depth_model = kMonolayer: eps_s,c from Eq. (28)-(29) of the disk area fraction, n from
  // NumberDensity(eps_s,c); the rate must follow that n (ExpectedPartnerDensityG0 uses the same
  // porosity.h functions). Box eps_s = 0.1: area fraction (0.1 / 0.8574)^(2/3) = 0.2387.
  CaseParams p = BoxCase(0.1, 16, 16, 1e-3, 40, 2, CollisionScheme::kNtc, true, 1.0);
  p.depth_model = DepthModel::kMonolayer;
  p.depth_m = kD;
  const double area_fraction = std::pow(0.1 / kMonolayerTo3D, 2.0 / 3.0);
  p.real_per_parcel =
      area_fraction * p.width_m * p.height_m / (40.0 * 256 * 0.25 * std::numbers::pi * kD * kD);
  const RateRun r = MeasureRate(p, 60, 0.05);
  EXPECT_NEAR(static_cast<double>(r.parcels), 40.0 * 256, 1.0);
  EXPECT_NEAR(BoxSolidsFraction(p, r.parcels), 0.1, 1e-3);
  std::printf("[NTC] monolayer rate measured/expected = %.4f\n", r.measured / r.expected);
  EXPECT_NEAR(r.measured / r.expected, 1.0, 0.03);
}

TEST(Dsmc, BoxCoolingSeriesAndCellCountersAreConsistent) {
  // The time series starts at theta0 exactly (rescaled initial state), time and cumulative
  // collisions grow; the per-cell counters of a step add up to the step's total, and the
  // "g0 = 1" count is the count divided by the cell's g0 of Eq. (3).
  const CaseParams p = BoxCase(0.2, 8, 8, 1e-3, 50, 2, CollisionScheme::kModifiedNanbu, true, 0.9);
  const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, 3200), kTheta0);
  const auto series = RunBoxCooling(p, 0.1 / nu0, 20, 5);
  ASSERT_EQ(series.size(), 5u);
  EXPECT_NEAR(series[0].theta, kTheta0, 1e-12);
  for (std::size_t k = 1; k < series.size(); ++k) {
    EXPECT_GT(series[k].time_s, series[k - 1].time_s);
    EXPECT_GE(series[k].parcel_collisions, series[k - 1].parcel_collisions);
    EXPECT_LT(series[k].theta, series[k - 1].theta);
  }
  BoxCooling box(p);
  box.Step(0.1 / nu0);
  const DsmcCellCounters& cc = box.dsmc().cell_counters();
  std::uint64_t sum = 0;
  for (std::size_t c = 0; c < cc.parcel_collisions.size(); ++c) {
    sum += cc.parcel_collisions[c];
    EXPECT_DOUBLE_EQ(cc.parcel_collisions_g0_one[c], cc.parcel_collisions[c] / cc.g0[c]);
    EXPECT_DOUBLE_EQ(cc.g0[c], RadialDistributionG0(cc.eps_s[c], 0.63));
  }
  EXPECT_EQ(sum, box.dsmc().totals().parcel_collisions);
  EXPECT_GT(sum, 0u);
}

TEST(Dsmc, RestartFromParcelsGivesTheSameBits) {
  // The DSMC keeps no state across steps (random numbers keyed by step and id, NTC's gmax
  // recomputed): a run continued by a fresh DsmcCollisions from the stored parcels and step
  // number matches the uninterrupted run bit for bit.
  for (CollisionScheme scheme : {CollisionScheme::kModifiedNanbu, CollisionScheme::kNtc}) {
    CaseParams p = BoxCase(0.1, 8, 8, 1e-3, 40, 2, scheme, true, 0.9);
    p.mu_f = 0.1;
    p.beta0 = 0.3;
    const Grid grid = BoxGrid(p);
    const double dt = 0.3 / CollisionFrequency(ExpectedPartnerDensityG0(p, 2560), kTheta0);
    Parcels a = InitBoxParcels(p);
    Parcels b = a;
    DsmcCollisions da(p, grid);
    for (std::uint64_t s = 0; s < 20; ++s) {
      FreeFlightPeriodic(a, grid, dt);
      da.Step(a, dt, s);
    }
    {
      DsmcCollisions db(p, grid);
      for (std::uint64_t s = 0; s < 10; ++s) {
        FreeFlightPeriodic(b, grid, dt);
        db.Step(b, dt, s);
      }
    }
    DsmcCollisions dc(p, grid);  // "restart" from b at step 10
    for (std::uint64_t s = 10; s < 20; ++s) {
      FreeFlightPeriodic(b, grid, dt);
      dc.Step(b, dt, s);
    }
    EXPECT_TRUE(SameBits(a.u, b.u));
    EXPECT_TRUE(SameBits(a.v, b.v));
    EXPECT_TRUE(SameBits(a.omega, b.omega));
    EXPECT_TRUE(SameBits(a.x, b.x));
    EXPECT_EQ(a.id, b.id);
  }
}

}  // namespace
}  // namespace riser::solver
