// Sub-models per scene: the dimensionless numbers of casespec/submodels against hand
// derivations, models.auto's verdicts, and runs showing that a sub-model models.auto drops changes
// the result by less than the tolerance (dilute riser) and that one it keeps would change it by
// more (dense box).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "case_probes.h"
#include "casespec/case_file.h"
#include "casespec/derived.h"
#include "casespec/submodels.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "casespec_test_util.h"
#include "solver/riser_simulation.h"
#include "solver/scene_box.h"

namespace riser::casespec {
namespace {

using testing::LoadExample;
namespace sv = riser::solver;

riser::v1::Case WithOverrides(const std::string& name, const std::vector<std::string>& overrides) {
  auto c = LoadExample(name);
  for (const auto& o : overrides) {
    const auto errs = ApplyOverride(c, o);
    EXPECT_TRUE(errs.empty()) << o << ": " << (errs.empty() ? "" : errs[0].ToString());
  }
  return c;
}

const SubModelEstimate& Find(const SubModelReport& r, SubModel m) {
  for (const auto& e : r.estimates)
    if (e.model == m) return e;
  ADD_FAILURE() << "sub-model not assessed";
  return r.estimates.front();
}

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// Table 1 (cases/riser_table1): d = 1e-4 m, rho_s = 1700, rho_g = 1.2, mu = 1.5e-5, Ug = 4.9,
// W = 0.08 m, depth 22.25 mm, 1e8 real particles/s, v_in = 1 m/s, 40 x 150 cells.
//   m_p = (pi/6) d^3 rho_s = 8.901e-10 kg; Gs = 1e8 m_p / (W depth) = 50.006 kg/m2s.
//   w_t = 0.41812 m/s (README: 0.418), g' = 9.81 (1 - 1.2/1700) = 9.80308, tau_p = w_t/g'
//   = 0.042652 s.
//   dilute eps = Gs / (rho_s (Ug - w_t)) = 50.006 / (1700 x 4.48188) = 0.0065631;
//     g0 = 1/(1 - (0.0065631/0.63)^(1/3)) = 1/(1 - 0.21838) = 1.27939;
//     nu = 6 eps g0 w_t / d = 6 x 0.0065631 x 1.27939 x 0.41812 / 1e-4 = 210.65 1/s;
//     N_c = nu tau_p = 8.985, effect N/(1+N) = 0.8998.
//   bottom eps = Gs / (rho_s v_in) = 0.029415; g0 = 1/(1 - 0.046691^(1/3)) = 1/(1 - 0.36004)
//     = 1.56260; nu = 6 x 0.029415 x 1.5626 x 0.41812 / 1e-4 = 1153.1; N_c = 49.18, effect 0.9801.
//   g0 effect at the bottom: (1 - 1/g0) N/(1+N) = (eps/eps_max)^(1/3) x 0.9801 = 0.36004 x 0.9801
//     = 0.35288 (for Eq. 3, 1 - 1/g0 is exactly the cube root of eps/eps_max).
//   rotation: mu_f x 0.9801 = 0.09801.
//   two-way coupling at the bottom: phi = 0.029415 x 1700 / (0.970585 x 1.2) = 42.93, 0.9772.
//   LES: Delta^2 = dx dy = 0.002 x 0.0066667 = 1.33333e-5 m2, nu_t = 0.05^1.5 Delta^2 Ug/W =
//     0.0111803 x 1.33333e-5 x 61.25 = 9.1306e-6 m2/s, nu = 1.25e-5, r = 0.73045;
//     St_Delta = tau_p Ug / Delta = 0.042652 x 4.9 / 0.0036515 = 57.235 (printed);
//     St_W = tau_p Ug / W = 0.042652 x 4.9 / 0.08 = 2.6124;
//     effect = (0.73045/1.73045) / 3.6124 = 0.42212 / 3.6124 = 0.11685.
//   collision probability per step at dt_max = 2e-4 s: 210.65 x 2e-4 = 0.04213 (dilute),
//     1153.1 x 2e-4 = 0.2306 (bottom).
TEST(SubModels, Table1RiserNumbersMatchHandDerivation) {
  const auto p = ToSolverParams(LoadExample("riser_table1"));
  const auto r = AssessSubModels(p, Derive(p));
  EXPECT_LT(Rel(r.reference_time_s, 0.042652), 2e-3);
  EXPECT_LT(Rel(r.eps_dilute, 0.0065631), 2e-3);
  EXPECT_LT(Rel(r.eps_dense, 0.029415), 1e-3);
  EXPECT_LT(Rel(r.g0_dilute, 1.27939), 1e-3);
  EXPECT_LT(Rel(r.g0_dense, 1.56260), 1e-3);
  EXPECT_LT(Rel(r.nu_dilute_hz, 210.65), 3e-3);
  EXPECT_LT(Rel(r.nu_dense_hz, 1153.1), 2e-3);
  EXPECT_LT(Rel(r.collision_probability_dilute, 0.04213), 3e-3);
  EXPECT_LT(Rel(r.collision_probability_dense, 0.2306), 2e-3);
  EXPECT_LT(Rel(r.filter_stokes_number, 57.235), 2e-3);
  EXPECT_LT(Rel(r.eddy_viscosity_ratio, 0.73045), 1e-4);
  EXPECT_LT(Rel(r.mass_loading_dense, 42.93), 1e-3);

  const auto& c = Find(r, SubModel::kCollisions);
  EXPECT_LT(Rel(c.number_dilute, 8.985), 4e-3);
  EXPECT_LT(Rel(c.number_dense, 49.18), 3e-3);
  EXPECT_NEAR(c.effect, 0.9801, 2e-4);
  EXPECT_NEAR(Find(r, SubModel::kRadialDistribution).effect, 0.35288, 3e-4);
  EXPECT_NEAR(Find(r, SubModel::kRotation).effect, 0.09801, 2e-5);
  EXPECT_NEAR(Find(r, SubModel::kTwoWayCoupling).effect, 0.9772, 2e-4);
  EXPECT_NEAR(Find(r, SubModel::kLes).effect, 0.11685, 3e-4);
}

// cases/box_cooling: eps_s = 0.05, theta0 = 0.01 m2/s2, end 0.1 s, dt 1e-4 s, no gas.
//   g0 = 1/(1 - (0.05/0.63)^(1/3)) = 1/(1 - 0.429744) = 1.753598; <|g|> = sqrt(pi 0.01) =
//   0.1772454; nu = 6 eps g0 <|g|> / d = 6 x 0.05 x 1.753598 x 0.1772454 / 1e-4 = 932.45 1/s;
//   no drag, so T_ref = end_s: N_c = 93.245, effect 0.989389; P per step = 0.093245;
//   g0 effect 0.429744 x 0.989389 = 0.425184; rotation 0.1 x 0.989389 = 0.0989389.
TEST(SubModels, BoxCoolingNumbersMatchHandDerivation) {
  const auto p = ToSolverParams(LoadExample("box_cooling"));
  const auto r = AssessSubModels(p, Derive(p));
  EXPECT_DOUBLE_EQ(r.reference_time_s, 0.1);
  EXPECT_LT(Rel(r.g0_dense, 1.753598), 1e-6);
  EXPECT_LT(Rel(r.nu_dense_hz, 932.45), 1e-5);
  EXPECT_LT(Rel(r.collision_probability_dense, 0.093245), 1e-5);
  ASSERT_EQ(r.estimates.size(), 3u);  // no gas: LES and two-way coupling do not act
  EXPECT_NEAR(Find(r, SubModel::kCollisions).effect, 0.989389, 1e-6);
  EXPECT_NEAR(Find(r, SubModel::kRadialDistribution).effect, 0.425184, 1e-6);
  EXPECT_NEAR(Find(r, SubModel::kRotation).effect, 0.0989389, 1e-7);
}

// At tolerance 0.05 the Table 1 riser keeps collisions (N_c = 49 at the dense bottom), g0 (0.35),
// rotation (0.098), LES (0.117) and two-way coupling (0.98); at 0.15 it drops LES and rotation;
// explicit switches stay.
TEST(SubModels, AutoKeepsCollisionsAtTheDenseRiserBottomAndKeepsExplicitSwitches) {
  auto c = WithOverrides("riser_table1", {"models.auto_tolerance=0.05"});
  auto p = ToSolverParams(c);
  EXPECT_EQ(p.models.collisions, sv::CollisionScheme::kModifiedNanbu);
  EXPECT_TRUE(p.models.radial_distribution);
  EXPECT_TRUE(p.models.rotation);
  EXPECT_TRUE(p.models.two_way_coupling);
  EXPECT_TRUE(p.models.les);
  EXPECT_DOUBLE_EQ(p.models_auto.tolerance, 0.05);
  ASSERT_EQ(p.models_auto.chosen.size(), 5u);
  EXPECT_EQ(p.models_auto.chosen[3].model, "LES");
  EXPECT_TRUE(p.models_auto.chosen[3].on);

  auto loose = WithOverrides("riser_table1", {"models.auto_tolerance=0.15"});
  const auto q = ToSolverParams(loose);
  EXPECT_FALSE(q.models.les);                 // 0.117 < 0.15
  EXPECT_FALSE(q.models.rotation);            // 0.098 < 0.15
  EXPECT_TRUE(q.models.radial_distribution);  // 0.35
  EXPECT_EQ(q.models.collisions, sv::CollisionScheme::kModifiedNanbu);

  c.mutable_models()->set_les(false);
  c.mutable_models()->set_rotation(false);
  p = ToSolverParams(c);
  EXPECT_FALSE(p.models.les);       // explicit, although needed
  EXPECT_FALSE(p.models.rotation);  // explicit, although needed
  EXPECT_EQ(p.models_auto.chosen.size(), 3u);
  EXPECT_TRUE(Validate(c).empty());
}

TEST(SubModels, BadToleranceIsRefusedNamingFieldValueAndRule) {
  for (const char* bad : {"0", "1", "-0.1", "1.5", "nan"}) {
    const auto c = WithOverrides("box_cooling", {std::string("models.auto_tolerance=") + bad});
    const auto v = Validate(c);
    ASSERT_EQ(v.size(), 1u) << bad;
    EXPECT_EQ(v[0].rule_id, "models.auto_tolerance.range");
    EXPECT_EQ(v[0].path, "models.auto_tolerance");
    EXPECT_EQ(v[0].ToString().rfind(std::string("models.auto_tolerance = ") + bad +
                                        ": must be in (0, 1) (the tolerance is",
                                    0),
              0u)
        << v[0].ToString();
    // The translation ignores a refused tolerance: the scene defaults stand.
    EXPECT_EQ(ToSolverParams(c).models.collisions, sv::CollisionScheme::kModifiedNanbu);
  }
}

// A small riser: 20 mm x 0.3 m, 4 x 30 cells, Table 1 particles and gas, 8500 parcels/s of
// real_per_parcel particles at v_in = 1 m/s, 0.45 s simulated, averaged from 0.15 s. With 2 real
// particles per parcel (dilute):
//   mass flow 17000 x 8.901e-10 = 1.5132e-5 kg/s, Gs = 1.5132e-5 / (0.02 x 0.02225) = 0.034003,
//   inlet eps_s = Gs / (rho_s v_in) = 2.0002e-5; g0 = 1/(1 - (3.1749e-5)^(1/3)) = 1.0327;
//   nu = 6 x 2.0002e-5 x 1.0327 x 0.41812 / 1e-4 = 0.5182 1/s; N_c = nu tau_p = 0.0221, so
//   dropping collisions is estimated at 0.0216 < 0.05 and models.auto drops them (and g0 and
//   rotation with them); phi = 2e-5 x 1700 / 1.2 = 0.0283 (0.0276) lets it drop the coupling too.
// With 2940 real particles per parcel the inlet is Table 1's (eps_s = 1470 x 2.0002e-5 = 0.029403,
// g0 = 1/(1 - 0.36004) = 1.5626, nu = 1152.6 1/s, N_c = 49.16, effect 0.9801): kept.
// The case fixes LES on and the coupling off so that the gas is the same in both runs of a pair
// and they differ by the collision sub-models alone.
std::vector<std::string> SmallRiser(int real_per_parcel) {
  std::vector<std::string> args = {"geometry.width_m=0.02",
                                   "geometry.height_m=0.3",
                                   "grid.nx=4",
                                   "grid.ny=30",
                                   "grid.subcells_x=1",
                                   "grid.subcells_y=2",
                                   "parcels.real_per_parcel=" + std::to_string(real_per_parcel),
                                   "parcels.inflow_rate=8500",
                                   "time.end_s=0.45",
                                   "time.averaging_start_s=0.15",
                                   "output.tracked_parcels=0",
                                   "output.snapshot_interval_s=0",
                                   "models.auto_tolerance=0.05",
                                   "models.les=true",
                                   "models.two_way_coupling=false"};
  for (const auto& o : riser::testing::CaseProbesWithin(0.02, 0.3)) args.push_back(o);
  return args;
}

struct ProfileRun {
  std::vector<double> band_counts;  // parcel-samples per height band over the averaging window
  std::uint64_t parcel_collisions = 0;
};

// Time-mean eps_s profile as parcel counts in 6 height bands, sampled every step of the averaging
// window (every parcel stands for the same number of real particles, so counts are eps_s up to a
// constant).
ProfileRun RunProfile(const sv::CaseParams& p) {
  sv::RiserSimulation sim(p);
  ProfileRun out;
  out.band_counts.assign(6, 0.0);
  while (sim.time_s() < p.end_time_s) {
    sim.Step(sim.NextDt());
    if (sim.time_s() < p.averaging_start_s) continue;
    const auto& y = sim.parcels().y;
    for (double yk : y) {
      const int b = std::min(5, std::max(0, static_cast<int>(6.0 * yk / p.height_m)));
      out.band_counts[b] += 1.0;
    }
  }
  out.parcel_collisions = sim.dsmc().totals().parcel_collisions;
  return out;
}

// Relative L1 difference of two time-mean eps_s profiles, against b.
double ProfileDifference(const ProfileRun& a, const ProfileRun& b) {
  double diff = 0, total = 0;
  for (std::size_t k = 0; k < b.band_counts.size(); ++k) {
    diff += std::abs(a.band_counts[k] - b.band_counts[k]);
    total += b.band_counts[k];
  }
  EXPECT_GT(total, 0);
  return total > 0 ? diff / total : 0.0;
}

sv::CaseParams FullCollisionModel(sv::CaseParams p) {
  p.models.collisions = sv::CollisionScheme::kModifiedNanbu;
  p.models.radial_distribution = true;
  p.models.rotation = true;
  return p;
}

TEST(SubModels, DiluteRiserDropsCollisionsAndTheEpsProfileChangesLessThanTheTolerance) {
  const auto c = WithOverrides("riser_table1", SmallRiser(2));
  ASSERT_TRUE(Validate(c).empty()) << Validate(c)[0].ToString();
  const auto auto_params = ToSolverParams(c);
  const auto r = AssessSubModels(auto_params, Derive(auto_params));
  const auto& col = Find(r, SubModel::kCollisions);
  EXPECT_LT(Rel(r.eps_dense, 2.0002e-5), 2e-3);
  EXPECT_LT(Rel(col.number_dense, 0.0221), 1e-2);
  ASSERT_EQ(auto_params.models.collisions, sv::CollisionScheme::kNone) << col.effect;
  EXPECT_FALSE(auto_params.models.radial_distribution);
  EXPECT_FALSE(auto_params.models.rotation);
  EXPECT_LT(Find(r, SubModel::kTwoWayCoupling).effect, 0.05);

  const ProfileRun a = RunProfile(auto_params);
  const ProfileRun f = RunProfile(FullCollisionModel(auto_params));
  // The comparison is not vacuous: the full model does collide, the auto one never.
  EXPECT_GT(f.parcel_collisions, 0u);
  EXPECT_EQ(a.parcel_collisions, 0u);
  const double rel = ProfileDifference(a, f);  // measured: 0.0059 (104 parcel collisions)
  RecordProperty("relative_profile_difference", std::to_string(rel));
  RecordProperty("full_model_parcel_collisions", std::to_string(f.parcel_collisions));
  EXPECT_LT(rel, auto_params.models_auto.tolerance);
}

TEST(SubModels, DenseRiserBottomKeepsCollisionsAndDroppingThemChangesTheEpsProfile) {
  const auto c = WithOverrides("riser_table1", SmallRiser(2940));
  ASSERT_TRUE(Validate(c).empty()) << Validate(c)[0].ToString();
  const auto auto_params = ToSolverParams(c);
  const auto r = AssessSubModels(auto_params, Derive(auto_params));
  const auto& col = Find(r, SubModel::kCollisions);
  EXPECT_LT(Rel(r.eps_dense, 0.029403), 2e-3);
  EXPECT_LT(Rel(col.number_dense, 49.16), 3e-3);
  ASSERT_EQ(auto_params.models.collisions, sv::CollisionScheme::kModifiedNanbu) << col.effect;
  EXPECT_TRUE(auto_params.models.radial_distribution);
  EXPECT_TRUE(auto_params.models.rotation);

  auto dropped = auto_params;
  dropped.models.collisions = sv::CollisionScheme::kNone;
  const ProfileRun k = RunProfile(auto_params);
  const ProfileRun d = RunProfile(dropped);
  EXPECT_GT(k.parcel_collisions, 0u);
  const double rel = ProfileDifference(d, k);  // measured: 0.107 (1.2e5 parcel collisions)
  RecordProperty("relative_profile_difference", std::to_string(rel));
  EXPECT_GT(rel, auto_params.models_auto.tolerance);
}

// A dense box (cases/box_cooling at eps_s = 0.3, 5 mm x 5 mm, 5 x 5 cells, 3 ms):
//   g0 = 1/(1 - (0.3/0.63)^(1/3)) = 1/(1 - 0.78090) = 4.5641; nu0 = 6 x 0.3 x 4.5641 x 0.177245
//   / 1e-4 = 14561 1/s; N_c = nu0 end_s = 43.68 -> effect 0.978: models.auto keeps collisions.
//   Haff (smooth): tau = 4 / ((1 - 0.81) nu0) = 1.4458 ms, theta(3 ms)/theta0 = 1/(1 + 2.0750)^2
//   = 0.1058; friction and rotation only add loss. Without collisions theta stays theta0, so the
//   relative change of the cooling result is about 0.89 > 0.05, and below the estimate 0.978
//   (which bounds 1 - (1 + x)^-2 in the smooth case).
TEST(SubModels, DenseBoxKeepsCollisionsAndWithoutThemHaffCoolingDoesNotHappen) {
  const auto c = WithOverrides(
      "box_cooling", {"box.eps_s=0.3", "geometry.width_m=0.005", "geometry.height_m=0.005",
                      "grid.nx=5", "grid.ny=5", "time.end_s=0.003", "models.auto_tolerance=0.05"});
  ASSERT_TRUE(Validate(c).empty()) << Validate(c)[0].ToString();
  const auto p = ToSolverParams(c);
  const auto r = AssessSubModels(p, Derive(p));
  const auto& col = Find(r, SubModel::kCollisions);
  EXPECT_LT(Rel(col.number_dense, 43.7), 2e-3);
  ASSERT_EQ(p.models.collisions, sv::CollisionScheme::kModifiedNanbu) << col.effect;
  EXPECT_TRUE(p.models.radial_distribution);

  const int steps = static_cast<int>(std::lround(p.end_time_s / p.fixed_dt_s));
  const auto kept = sv::RunBoxCooling(p, p.fixed_dt_s, steps, steps);
  auto dropped_params = p;
  dropped_params.models.collisions = sv::CollisionScheme::kNone;
  const auto dropped = sv::RunBoxCooling(dropped_params, p.fixed_dt_s, steps, steps);
  const double theta0 = kept.front().theta;
  const double kept_ratio = kept.back().theta / theta0;
  const double dropped_ratio = dropped.back().theta / theta0;
  EXPECT_NEAR(dropped_ratio, 1.0, 1e-12);  // nothing cools a box without collisions
  EXPECT_LT(kept_ratio, 0.1058 * 1.1);     // Haff or faster (friction)
  // Relative change of the cooled temperature, taken against theta0 (the dropped run's value).
  const double rel = std::abs(dropped_ratio - kept_ratio);
  RecordProperty("relative_theta_change", std::to_string(rel));
  EXPECT_GT(rel, p.models_auto.tolerance);
  EXPECT_LT(rel, col.effect);
}

}  // namespace
}  // namespace riser::casespec
