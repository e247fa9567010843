// The collision rate of both DSMC schemes in a dense elastic smooth box against kinetic theory
// (docs/dsmc.md, "Dense gas: group momentum"), the cause of the printed Nanbu scheme's deficit
// there (its one-sided updates make each group's momentum random-walk, draining the groups'
// internal temperature), and the bits of the dense box on 1 and 2 threads.
//
// Box: the box_cooling geometry of cases/box_cooling.textproto at higher solids fraction, a
// periodic 10 mm x 10 mm x 1 mm slab of 10 x 10 cells with 2 x 2 sub-cells and 382 parcels per cell
// (M = 38,200, N_p = 95.5 parcels per group on average), d = 0.1 mm, g0 of Eq. (3) on. The
// sub-cell is 0.5 mm = 2.6 / 18.9 / 85 mean free paths at eps_s 0.05 / 0.2 / 0.4, so in the denser
// boxes a parcel stays in its group for many collisions. Sanitizer builds use 5 x 5 cells of the
// same size and count (M = 9,550): the same groups and the same expected rate per parcel (below),
// a quarter of the work.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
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
namespace {

using testing::BoxCase;
using testing::CollisionFrequency;
using testing::ExpectedPartnerDensityG0;
using testing::kD;
using testing::kTheta0;

#if defined(__SANITIZE_ADDRESS__)
constexpr int kCells = 5;
#else
constexpr int kCells = 10;
#endif
constexpr double kCellM = 1e-3;
constexpr int kParcelsPerCell = 382;

CaseParams DenseBox(double eps_s, CollisionScheme scheme) {
  return BoxCase(eps_s, kCells, kCells, kCellM, kParcelsPerCell, 2, scheme, true, 1.0);
}

const char* Name(CollisionScheme s) { return s == CollisionScheme::kNtc ? "NTC" : "Nanbu"; }

// Translational temperature about the mean of each sub-cell (the collision groups: every sub-cell
// holds ~95 parcels, so merging of single parcels never happens here), per component, with the
// unbiased divisor 2 sum_s (N_s - 1): for independent velocities of temperature theta its
// expectation is theta whatever the counts.
double SubcellTemperature(const Parcels& p, const CaseParams& c) {
  const int sx = c.nx * c.subcells_x;
  const int sy = c.ny * c.subcells_y;
  std::vector<double> su(sx * sy), sv(sx * sy);
  std::vector<double> n(sx * sy);
  std::vector<int> key(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    const int i = std::min(sx - 1, static_cast<int>(p.x[k] / c.width_m * sx));
    const int j = std::min(sy - 1, static_cast<int>(p.y[k] / c.height_m * sy));
    key[k] = j * sx + i;
    su[key[k]] += p.u[k];
    sv[key[k]] += p.v[k];
    n[key[k]] += 1;
  }
  double dof = 0;
  for (int s = 0; s < sx * sy; ++s) {
    if (n[s] < 1) continue;
    su[s] /= n[s];
    sv[s] /= n[s];
    dof += n[s] - 1;
  }
  double sum = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double a = p.u[k] - su[key[k]];
    const double b = p.v[k] - sv[key[k]];
    sum += a * a + b * b;
  }
  return sum / (2.0 * dof);
}

struct DenseRun {
  double ratio = 0;        // parcel collisions counted / expected over the run
  double binomial = 0;     // counted / expected from the binomial mean of the cell counts
  double collisions = 0;   // parcel collisions per parcel
  double max_theta = 0;    // largest |theta / theta0 - 1| after any step
  double final_theta = 0;  // theta / theta0 at the end
  std::size_t parcels = 0;
};

// Runs t_coll collision times (nu0 t) in steps of nu0 dt = nu_dt. Expected count: kinetic theory
// cell by cell for the counts of each step, sum_c N_c nu_c dt with nu_c = n_c (N_c - 1)/N_c pi d^2
// g0(eps_s,c) sqrt(pi theta) and theta at the start of the step (ExpectedStepCollisions). That
// holds the O(1/N) corrections: the partner density (N_c - 1)/N_c n_c (a parcel does not collide
// with itself), and the cell-count fluctuations, which the convex g0 turns into a rate above
// n pi d^2 g0(eps_s) sqrt(pi theta): for binomial counts by 2 (d ln g0 / d ln eps) / N_c at leading
// order (exactly ExpectedPartnerDensityG0: +0.1% at eps_s 0.05, +0.4% at 0.2, +2.0% at 0.4 with
// N_c = 382). The counts of one box are a sample of 100 cells (25 in sanitizer builds), which
// positions change slowly in dense gas (a parcel diffuses over a cell in hundreds of collisions),
// so one box differs from the binomial mean by up to ~1% at eps_s 0.4 (per cell the weight
// N_c (N_c - 1) g0 has sd ~ (2 + d ln g0/d ln eps) / sqrt(N_c) = 20%, over 100 cells 2%): the
// step's own counts are the expectation, the binomial one is printed.
DenseRun RunDense(const CaseParams& p, double t_coll, double nu_dt, DsmcSettings set = {}) {
  BoxCooling box(p, set);
  DenseRun r;
  r.parcels = box.parcels().size();
  const double m = static_cast<double>(r.parcels);
  const double n_eff = ExpectedPartnerDensityG0(p, r.parcels);
  const double dt = nu_dt / CollisionFrequency(n_eff, kTheta0);
  const int steps = static_cast<int>(std::ceil(t_coll / nu_dt));
  double expected = 0;
  r.binomial = 0;
  for (int s = 0; s < steps; ++s) {
    const double theta = GranularTemperature(box.parcels());
    r.binomial += m * CollisionFrequency(n_eff, theta) * dt;
    box.Step(dt);
    expected += testing::ExpectedStepCollisions(box.dsmc(), p, theta, dt, false);
    const double th = GranularTemperature(box.parcels()) / kTheta0;
    r.max_theta = std::max(r.max_theta, std::fabs(th - 1.0));
    r.final_theta = th;
  }
  const double counted = static_cast<double>(box.dsmc().totals().parcel_collisions);
  r.ratio = counted / expected;
  r.binomial = counted / r.binomial;
  r.collisions = counted / m;
  return r;
}

struct RateCase {
  CollisionScheme scheme;
  double eps_s;
};

class DenseRate : public ::testing::TestWithParam<RateCase> {};

TEST_P(DenseRate, ElasticSmoothBoxRateMatchesKineticTheoryOverFiftyCollisionTimes) {
  // Per-parcel rate n_eff pi d^2 sqrt(pi theta) (RunDense), counted over 50 collision times in
  // steps of nu0 dt = 0.5 (the guard sub-cycles where its bound exceeds 0.5): about 50 M =
  // 1.9e6 parcel collisions, counting sd below 0.1%. Tolerance 1.5%. The printed one-sided Nanbu
  // scheme fails this by 3-5% at eps_s 0.2 (SeedNanbu test below); NTC and the group-conserving
  // Nanbu (the default) must not.
  //
  // Theta: both schemes conserve momentum and energy exactly when elastic and smooth (NTC per
  // pair; Nanbu per group and sub-step), so theta changes by rounding only: about 1e-16 per
  // update, a few times 1e-16 sqrt(number of updates ~ 1e7 per parcel array pass) relative; bound
  // 1e-11. (The printed scheme's energy is a martingale instead: relative sd sqrt(2 C) / M after C
  // parcel collisions, SeedNanbu test below.)
  const RateCase rc = GetParam();
  const CaseParams p = DenseBox(rc.eps_s, rc.scheme);
  const DenseRun r = RunDense(p, 50.0, 0.5);
  const double g0 = RadialDistributionG0(rc.eps_s, 0.63);
  std::printf(
      "[%s] eps_s %.2f: M %zu, %.1f collisions per parcel, rate measured/kinetic %.4f "
      "(against the binomial mean %.4f; n_eff / (n g0) = %.4f), max |theta/theta0 - 1| = %.2e\n",
      Name(rc.scheme), rc.eps_s, r.parcels, r.collisions, r.ratio, r.binomial,
      ExpectedPartnerDensityG0(p, r.parcels) / (NumberDensity(rc.eps_s, kD) * g0), r.max_theta);
  EXPECT_GE(r.collisions, 49.0);
  EXPECT_NEAR(r.ratio, 1.0, 0.015);
  EXPECT_LT(r.max_theta, 1e-11);
}

INSTANTIATE_TEST_SUITE_P(SchemesAndSolidsFractions, DenseRate,
                         ::testing::Values(RateCase{CollisionScheme::kModifiedNanbu, 0.05},
                                           RateCase{CollisionScheme::kModifiedNanbu, 0.2},
                                           RateCase{CollisionScheme::kModifiedNanbu, 0.4},
                                           RateCase{CollisionScheme::kNtc, 0.05},
                                           RateCase{CollisionScheme::kNtc, 0.2},
                                           RateCase{CollisionScheme::kNtc, 0.4}),
                         [](const auto& param_info) {
                           return std::string(Name(param_info.param.scheme)) + "_eps" +
                                  std::to_string(
                                      static_cast<int>(std::lround(param_info.param.eps_s * 100)));
                         });

TEST(SeedNanbu, OneSidedUpdatesDrainTheGroupTemperatureAtTwoOverNpPerCollision) {
  // The cause of the printed scheme's deficit. A collision of i with k changes only i, by
  // Delta = -(g.n) n, so the group's mean velocity V changes by Delta / N_p. For the group's
  // internal sum K = sum_j |v_j - V|^2 (= 2 (N_p - 1) theta_int):
  //   dK = -2 ((v_i + v_k)/2 - V).n (g.n) - (g.n)^2 / N_p;
  // the first term averages to zero (its mean over the impact angle, (2/3)(|v_i - V|^2 -
  // |v_k - V|^2)/2, is odd in i <-> k, and every ordered pair is drawn with the same P_ik), the
  // second to -<(g.n)^2> / N_p = -4 theta / N_p (collisions sample |g| with weight |g|:
  // <|g|^3>/<|g|> = 6 theta, <cos^2 a> = 2/3). Nothing within a group restores V, so with G groups
  // in M parcels and C collisions per parcel (N_p C per group), while parcels stay in their groups,
  //   sum_s K_s falls by 4 theta C G  =>  theta_sub / theta = 1 - 2 C / (M/G - 1)
  // for the sub-cell temperature of SubcellTemperature (divisor 2 sum (N_s - 1) = 2 (M - G)).
  // Parcels leaving and entering groups carry the differences away, so that is an upper bound on
  // the drain; measured 0.8 of it after one collision per parcel at eps_s 0.2 (sub-cells 19 mean
  // free paths wide), 0.88 with one sub-cell per cell (N_p = 382), 0.78 with 4 x 4 (N_p = 24).
  // Noise: the cross term 2 sum_s N_s V_s . dV_s of the groups' initial means with their changes
  // has zero mean and relative sd ~ sqrt(2 / (G C)), 0.07 for G = 400 groups and C = 1 (measured
  // 0.06 over six seeds: ratios 0.79-0.97); the mean over four seeds has sd ~0.035. Check: mean
  // ratio in [0.6, 1.0], more than 4 sd either side of the measured 0.87. With group conservation
  // (the default) the drain must vanish: |mean drain| below 0.1 of the bound (its noise, that of
  // the sub-cell means of independent velocities, sqrt(1/G) / (N_p - 1) = 0.0005, is 0.025 of
  // the bound per seed). This part runs the full 10 x 10 box in every build (4 steps per seed).
  // The same one-sided scheme then runs 7% below kinetic theory for the step's cell counts over
  // 50 collision times (the sub-cell internal temperature settles ~15% below theta; against the
  // binomial mean of the counts the deficit is 4%, because the mean flow it feeds raises the
  // cell-count variance, which the convex g0 turns into a higher rate): checked to be outside the
  // 1.5% of DenseRate (below 0.985), so that test can fail. Its theta is a martingale: dE_i =
  // -(V.n)(g.n) with the pair's centre-of-mass velocity V independent of g and n, variance
  // (theta/2) <g_n^2> = 2 theta^2 per collision, so after C parcel collisions per parcel theta /
  // theta0 - 1 has sd sqrt(2 C M) / M = sqrt(2 C / M) (0.051 for C = 50, M = 38,200); the largest
  // excursion of a random walk over the run exceeds 4 sd with probability below 1e-4 (reflection
  // principle: 2 P(Z > 4) = 6e-5); bound 4 sd.
  DsmcSettings seed;
  seed.nanbu_group_conservation = false;
  const CaseParams p = DenseBox(0.2, CollisionScheme::kModifiedNanbu);
  CaseParams full =
      BoxCase(0.2, 10, 10, kCellM, kParcelsPerCell, 2, p.models.collisions, true, 1.0);
  const double groups = static_cast<double>(full.nx * full.ny * full.subcells_x * full.subcells_y);
  for (int conserve = 0; conserve < 2; ++conserve) {
    DsmcSettings set;
    set.nanbu_group_conservation = conserve == 1;
    double sum_ratio = 0;
    constexpr int kSeeds = 4;
    for (int k = 0; k < kSeeds; ++k) {
      full.seed = 1 + k;
      BoxCooling box(full, set);
      const double m = static_cast<double>(box.parcels().size());
      const double nu0 =
          CollisionFrequency(ExpectedPartnerDensityG0(full, box.parcels().size()), 1.0);
      for (int s = 0; s < 4; ++s) box.Step(0.25 / nu0);
      const double c = static_cast<double>(box.dsmc().totals().parcel_collisions) / m;
      const double drain =
          1.0 - SubcellTemperature(box.parcels(), full) / GranularTemperature(box.parcels());
      const double bound = 2.0 * c / (m / groups - 1.0);
      std::printf(
          "[Nanbu%s] seed %d, after %.3f collisions per parcel: sub-cell temperature drain %.5f, "
          "no-exchange bound 2C/(N_p - 1) = %.5f, ratio %.3f\n",
          conserve ? ", group conservation" : ", printed scheme", 1 + k, c, drain, bound,
          drain / bound);
      sum_ratio += drain / bound;
    }
    const double mean = sum_ratio / kSeeds;
    if (conserve) {
      EXPECT_LT(std::fabs(mean), 0.1);
    } else {
      EXPECT_GT(mean, 0.6);
      EXPECT_LT(mean, 1.0);
    }
  }
  const DenseRun r = RunDense(p, 50.0, 0.5, seed);
  const double sd = std::sqrt(2.0 * r.collisions / static_cast<double>(r.parcels));
  std::printf(
      "[Nanbu, printed scheme] eps_s 0.2: rate measured/kinetic %.4f (against the "
      "binomial mean %.4f) over %.1f collisions per parcel, max |theta/theta0 - 1| = %.4f "
      "(4 sd bound %.4f)\n",
      r.ratio, r.binomial, r.collisions, r.max_theta, 4.0 * sd);
  EXPECT_LT(r.ratio, 0.985);
  EXPECT_LT(r.max_theta, 4.0 * sd);
}

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(DenseBox, SameBitsOnOneAndTwoThreads) {
#ifdef _OPENMP
  // eps_s 0.4 with Table 1's friction (e 0.9, mu_f 0.1, beta0 0.3) and rotation, nu0 dt = 1.5 so
  // the guard sub-cycles: the group conservation step (sums in slot order within one cell) must
  // give the same bits whatever thread runs the cell.
  for (CollisionScheme scheme : {CollisionScheme::kModifiedNanbu, CollisionScheme::kNtc}) {
    CaseParams p = DenseBox(0.4, scheme);
    p.e_pp = 0.9;
    p.mu_f = 0.1;
    p.beta0 = 0.3;
    const double nu0 = CollisionFrequency(ExpectedPartnerDensityG0(p, BoxParcelCount(p)), kTheta0);
    Parcels out[2];
    DsmcTotals tot[2];
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(t + 1);
      BoxCooling box(p);
      for (int s = 0; s < 10; ++s) box.Step(1.5 / nu0);
      out[t] = box.parcels();
      tot[t] = box.dsmc().totals();
    }
    EXPECT_TRUE(SameBits(out[0].x, out[1].x)) << Name(scheme);
    EXPECT_TRUE(SameBits(out[0].u, out[1].u)) << Name(scheme);
    EXPECT_TRUE(SameBits(out[0].v, out[1].v)) << Name(scheme);
    EXPECT_TRUE(SameBits(out[0].omega, out[1].omega)) << Name(scheme);
    EXPECT_EQ(out[0].id, out[1].id);
    EXPECT_EQ(tot[0].parcel_collisions, tot[1].parcel_collisions);
    EXPECT_GT(tot[0].subcycled_cell_steps, 0u);
    EXPECT_GT(tot[0].sliding, 0u);
  }
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

}  // namespace
}  // namespace riser::solver
