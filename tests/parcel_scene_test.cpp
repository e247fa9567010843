// Scene single_parcel: a tracked parcel in still gas, its trajectory recorded.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/case_params.h"
#include "solver/drag_difelice.h"
#include "solver/scene_single_parcel.h"

namespace riser::solver {
namespace {

CaseParams Case() {
  CaseParams c;
  c.scene = Scene::kSingleParcel;
  c.width_m = 0.08;
  c.height_m = 1.0;
  c.nx = 40;
  c.ny = 150;
  c.d_p = 1e-4;
  c.rho_s = 1700;
  c.rho_g = 1.2;
  c.mu_g = 1.5e-5;
  c.e_pw = 0.9;
  c.e_pw_t = 0.3;
  c.release_x_m = 0.07;
  c.release_y_m = 0.9;
  c.release_u = 3.0;  // thrown at the right wall
  c.release_v = 1.0;
  c.end_time_s = 0.5;
  return c;
}

TEST(ParcelScene, SingleParcelTrackIsRecordedAndBouncesOffTheWall) {
  // Thrown at 3 m/s towards the wall 1 cm away with tau_p = 63 ms: it reaches x = W after ~4 ms
  // (slip Re ~ 24, faster drag than Stokes), rebounds (u < 0, spin zeroed), then settles.
  const auto track = RunSingleParcel(Case(), 2000.0);
  ASSERT_GT(track.size(), 2u);
  EXPECT_EQ(track.front().t_s, 0.0);
  EXPECT_EQ(track.front().omega, 2000.0);
  bool bounced = false;
  for (std::size_t k = 1; k < track.size(); ++k) {
    EXPECT_GT(track[k].t_s, track[k - 1].t_s);
    EXPECT_GE(track[k].x_m, 0.0);
    EXPECT_LE(track[k].x_m, 0.08);
    if (track[k].u < 0 && track[k - 1].u > 0) {
      bounced = true;
      EXPECT_EQ(track[k].omega, 0.0);
    }
  }
  EXPECT_TRUE(bounced);
  EXPECT_NEAR(track.back().t_s, 0.5, 1e-12);
  EXPECT_LT(track.back().v, 0.0);
  EXPECT_LT(std::abs(track.back().u), 1e-3);
}

TEST(ParcelScene, TrackEndsWhenTheParcelLeaves) {
  CaseParams c = Case();
  c.release_u = 0;
  c.release_v = 0;
  c.release_y_m = 0.01;  // falls through the inlet within ~0.05 s
  c.end_time_s = 1.0;
  const auto track = RunSingleParcel(c);
  EXPECT_LT(track.back().t_s, 0.2);
  EXPECT_GE(track.back().y_m, 0.0);
}

}  // namespace
}  // namespace riser::solver
