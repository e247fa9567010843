// The demo riser (cases/riser_demo.textproto) run as a user runs it, checked against what the seed
// paper reports for this riser (Sec. 4, Fig. 8) and against the conservation of solids mass:
//   - 0 < eps_s < eps_s,max (0.63) in every cell of the time-mean field and of every snapshot;
//   - the time-mean eps_s falls with height (Fig. 8: "The particle concentration decreases along
//     the height");
// Not checked, because riser does not reproduce it: the core-annulus of Fig. 8 (denser near the
// walls). With collisions resolved the wall layer is hotter and more dilute than the core; the
// measurements and the mechanism are in docs/riser.md, "Core-annulus".
//   - solids mass in = out + accumulation, from the parcel counters (exact: every parcel carries
//     the same mass) and from the deposited eps_s field (within 2%).
// The run is the demo itself, shortened to 2.5 s with averaging from 1 s (the riser fills in
// ~0.3 s), so it costs about a minute in Release; it is labelled "long" and skipped in the
// sanitizer pass (deploy/run-tests.sh), whose other tests cover the same code paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "store/h5_file.h"

namespace riser {
namespace {

// The run itself is the ctest fixture RiserDemo.Run (tests/CMakeLists.txt), made once by
// riser-worker; RISER_DEMO_RESULT names its result file.
class RiserDemo : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* path = std::getenv("RISER_DEMO_RESULT");
    ASSERT_NE(path, nullptr) << "RISER_DEMO_RESULT is not set";
    ASSERT_TRUE(std::filesystem::exists(path)) << path << ": the demo run left no result";
    reader_ = std::make_unique<store::H5Reader>(path);
    const auto shape = reader_->Shape("/mean/eps_s");
    ny_ = static_cast<int>(shape.at(0));
    nx_ = static_cast<int>(shape.at(1));
    eps_ = reader_->ReadVector("/mean/eps_s");
  }

  // Mean of the time-mean eps_s over rows [j0, j1) and columns [i0, i1).
  double Band(int j0, int j1, int i0, int i1) const {
    double s = 0;
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i) s += eps_[static_cast<std::size_t>(j * nx_ + i)];
    return s / ((j1 - j0) * (i1 - i0));
  }

  std::unique_ptr<store::H5Reader> reader_;
  std::vector<double> eps_;
  int nx_ = 0, ny_ = 0;
};

TEST_F(RiserDemo, SolidsFractionIsPositiveAndBelowPackingEverywhere) {
  // Every cell is visited by parcels over 1.5 s of averaging (~2e3 parcels cross the riser), so
  // the time mean is > 0 in every cell; eps_s,max = 0.63 (Eq. 3) bounds it, and each snapshot.
  for (double e : eps_) {
    EXPECT_GT(e, 0.0);
    EXPECT_LT(e, 0.63);
  }
  const auto snaps = reader_->ListGroup("/snapshots");
  ASSERT_FALSE(snaps.empty());
  for (const auto& k : snaps) {
    for (double e : reader_->ReadVector("/snapshots/" + k + "/eps_s")) {
      EXPECT_GE(e, 0.0) << "snapshot " << k;
      EXPECT_LT(e, 0.63) << "snapshot " << k;
    }
  }
}

TEST_F(RiserDemo, MeanSolidsFractionFallsWithHeight) {
  // Parcels enter at 1 m/s and accelerate towards U_g - v_t ~ 4.5 m/s over a few tau_p
  // (tau_p = 0.063 s, a few tens of cm): at a constant solids flux eps_s ~ Gs / (rho_s v_p) falls
  // as they accelerate. Compared: the bottom fifth against the top fifth of the riser, whole width.
  const int fifth = ny_ / 5;
  const double bottom = Band(0, fifth, 0, nx_);
  const double top = Band(ny_ - fifth, ny_, 0, nx_);
  EXPECT_GT(bottom, 1.1 * top) << "bottom " << bottom << " top " << top;
}

TEST_F(RiserDemo, SolidsMassInEqualsOutPlusAccumulation) {
  const double in = reader_->ReadDoubleAttribute("/mass_balance", "mass_in_kg");
  const double out_top = reader_->ReadDoubleAttribute("/mass_balance", "mass_out_top_kg");
  const double out_bottom = reader_->ReadDoubleAttribute("/mass_balance", "mass_out_bottom_kg");
  const double inside = reader_->ReadDoubleAttribute("/mass_balance", "mass_in_domain_kg");
  ASSERT_GT(in, 0);
  // Gs = 50 kg/m2s over the 0.08 m x 0.02225 m inlet for 2.5 s: 0.2225 kg in.
  EXPECT_NEAR(in, 50.0 * 0.08 * 0.02225 * 2.5, 0.01 * in);
  EXPECT_NEAR(in, out_top + out_bottom + inside, 0.02 * in);
  // The deposited solids fraction holds the same mass as the parcels inside (the deposition
  // kernel folds its weight at the walls, inlet and outlet, so it conserves mass).
  const double from_eps =
      reader_->ReadDoubleAttribute("/mass_balance", "mass_in_domain_from_eps_s_kg");
  EXPECT_NEAR(from_eps, inside, 0.02 * inside);
}

}  // namespace
}  // namespace riser
