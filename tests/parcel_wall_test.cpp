// Side walls, Eq. (30)-(31): restitution values and containment of fast parcels at large dt.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "solver/fields.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"
#include "solver/wall_restitution.h"

namespace riser::solver {
namespace {

TEST(ParcelWalls, Eq31ValuesAtZeroFortyFiveAndNinetyDegrees) {
  // Eq. (31) by hand, beta in radians:
  //  beta = 0:      e_n = 1, e_t = 1.
  //  beta = pi/4 = 0.785398: e_n = 1 - 0.326647 + 0.308055 - 0.141466 = 0.839942,
  //                          e_t = 1 - 1.665044 + 1.898357 - 0.532920 = 0.700392.
  //  beta = pi/2 = 1.570796: e_n = 1 - 0.653294 + 1.232220 - 1.131729 = 0.447197,
  //                          e_t = 1 - 3.330088 + 7.593427 - 4.263363 = 0.999976.
  const RestitutionPair e0 = ImpactAngleRestitution(0.0);
  EXPECT_DOUBLE_EQ(e0.e_n, 1.0);
  EXPECT_DOUBLE_EQ(e0.e_t, 1.0);
  const RestitutionPair e45 = ImpactAngleRestitution(std::numbers::pi / 4);
  EXPECT_NEAR(e45.e_n, 0.839942, 2e-6);
  EXPECT_NEAR(e45.e_t, 0.700392, 2e-6);
  const RestitutionPair e90 = ImpactAngleRestitution(std::numbers::pi / 2);
  EXPECT_NEAR(e90.e_n, 0.447197, 2e-6);
  EXPECT_NEAR(e90.e_t, 0.999976, 2e-6);
  // The impact angle is measured from the wall surface.
  EXPECT_NEAR(ImpactAngle(-2.0, 2.0), std::numbers::pi / 4, 1e-15);
  EXPECT_NEAR(ImpactAngle(-2.0, 0.0), std::numbers::pi / 2, 1e-15);
  EXPECT_NEAR(ImpactAngle(0.0, 3.0), 0.0, 1e-15);
}

TEST(ParcelWalls, Eq30ReboundAtFortyFiveDegrees) {
  // A parcel 1 mm beyond x = 0 moving at (-2, 2) m/s: u' = -e_n u, v' = e_t v with the 45-degree
  // values, and it ends e_n x 1 mm inside.
  WallLaw law{WallRestitution::kImpactAngle, 0.9, 0.3};
  double x = -1e-3, u = -2.0, v = 2.0;
  EXPECT_EQ(ReflectAtSideWalls(x, u, v, 0.08, law), 1);
  const RestitutionPair e = ImpactAngleRestitution(std::numbers::pi / 4);
  EXPECT_NEAR(u, 2.0 * e.e_n, 1e-15);
  EXPECT_NEAR(v, 2.0 * e.e_t, 1e-15);
  EXPECT_NEAR(x, 1e-3 * e.e_n, 1e-18);
  // Constant law: e_pw = 0.9, e_pw_t = 0.3 at the right wall.
  WallLaw constant{WallRestitution::kConstant, 0.9, 0.3};
  x = 0.081;
  u = 5.0;
  v = -1.0;
  EXPECT_EQ(ReflectAtSideWalls(x, u, v, 0.08, constant), 1);
  EXPECT_NEAR(u, -4.5, 1e-15);
  EXPECT_NEAR(v, -0.3, 1e-15);
  EXPECT_NEAR(x, 0.08 - 0.9e-3, 1e-15);
}

// 1e5 parcels with lateral speeds up to 500 m/s moved through the driver with dt = 0.05 s (up to
// 25 m, ~300 channel widths per step) in a still gas; none may end a step outside [0, W].
void CheckContainment(WallLaw law, bool rotation) {
  Grid g;
  g.nx = 40;
  g.ny = 10;
  g.width_m = 0.08;
  g.height_m = 1e4;  // tall, so that the test is about the side walls
  ParcelPushConfig cfg;
  cfg.wall = law;
  cfg.rotation = rotation;
  cfg.gravity = 0.0;
  ParcelPush push(cfg, g);
  GasFields f(g);
  Parcels P;
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> ux(0.0, g.width_m), uu(-500.0, 500.0);
  for (int k = 0; k < 100000; ++k) P.push_back(ux(gen), 5000.0, uu(gen), uu(gen), 1e3, k);
  for (int step = 0; step < 5; ++step) {
    push.Move(P, f, 0.05, step, 0.05 * step);
    std::size_t outside = 0;
    for (std::size_t k = 0; k < P.size(); ++k) {
      if (!(P.x[k] >= 0.0 && P.x[k] <= g.width_m)) ++outside;
    }
    ASSERT_EQ(outside, 0u) << "step " << step;
  }
  EXPECT_GT(push.counters().wall_impacts, 100000u);
}

TEST(ParcelWalls, FastParcelsAtLargeDtNeverEndOutside) {
  CheckContainment(WallLaw{WallRestitution::kImpactAngle, 0.9, 0.3}, true);
  CheckContainment(WallLaw{WallRestitution::kConstant, 0.9, 0.3}, false);
  // e_n = 1: no loss, so a parcel crossing hundreds of widths reaches the mirror-image fold.
  CheckContainment(WallLaw{WallRestitution::kConstant, 1.0, 1.0}, false);
}

TEST(ParcelWalls, SpinIsSetToZeroAtWallContact) {
  Grid g;
  g.nx = 4;
  g.ny = 4;
  g.width_m = 0.08;
  g.height_m = 1.0;
  ParcelPushConfig cfg;
  cfg.gravity = 0;
  ParcelPush push(cfg, g);
  GasFields f(g);
  Parcels P;
  P.push_back(0.079, 0.5, 10.0, 0.0, 500.0, 0);  // reaches the right wall within the step
  P.push_back(0.040, 0.5, 0.0, 0.0, 500.0, 1);   // stays clear
  push.Move(P, f, 1e-3, 0, 0.0);
  EXPECT_EQ(P.omega[0], 0.0);
  EXPECT_GT(P.omega[1], 0.0);
  EXPECT_LT(P.omega[1], 500.0);
  EXPECT_LT(P.u[0], 0.0);
}

}  // namespace
}  // namespace riser::solver
