// The demo riser (cases/riser_demo.textproto) run as a user runs it, checked against what the seed
// paper reports for this riser (Sec. 4, Fig. 8) and against the conservation of solids mass:
//   - 0 < eps_s < eps_s,max (0.63) in every cell of the time-mean field and of every snapshot;
//   - the time-mean eps_s falls with height (Fig. 8: "The particle concentration decreases along
//     the height");
//   - the core-annulus of Fig. 8: the wall columns denser than the core, which this case (the
//     literal Table 1 reading B) gives and the slab reading C does not (its wall layer is hotter
//     and more dilute; docs/riser.md, "Core–annulus");
//   - solids mass in = out + accumulation, from the parcel counters (exact: every parcel carries
//     the same mass) and from the deposited eps_s field (within 2%).
// The run is the demo itself, shortened to 2.5 s with averaging from 1 s (the riser fills in
// ~0.3 s), so it costs about a minute in Release; it is labelled "long" and skipped in the
// sanitizer pass (deploy/run-tests.sh), whose other tests cover the same code paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numbers>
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
  // the time mean is > 0 in every cell, and it stays below eps_s,max = 0.63 (Eq. 3; measured
  // maximum 0.04, in the wall layer).
  for (double e : eps_) {
    EXPECT_GT(e, 0.0);
    EXPECT_LT(e, 0.63);
  }
  // Instantaneous fields never leave [0, 0.63]. In the monolayer reading a parcel of 100 real
  // particles alone gives a 2 mm x 6.7 mm cell eps_s = 0.012 and 14 of them reach the packing
  // bound, so the densest wall clusters occasionally fill a cell: the deposition then holds eps_g
  // at 1 - eps_s,max (counted in eps_bound_hits). Measured: 14 of 36 000 cell-snapshots at the
  // bound (0.04%); the test allows 0.5%.
  const auto snaps = reader_->ListGroup("/snapshots");
  ASSERT_FALSE(snaps.empty());
  std::size_t cells = 0, at_bound = 0;
  for (const auto& k : snaps) {
    for (double e : reader_->ReadVector("/snapshots/" + k + "/eps_s")) {
      EXPECT_GE(e, 0.0) << "snapshot " << k;
      EXPECT_LE(e, 0.63 + 1e-12) << "snapshot " << k;
      ++cells;
      if (e >= 0.63 - 1e-12) ++at_bound;
    }
  }
  EXPECT_LT(static_cast<double>(at_bound), 0.005 * static_cast<double>(cells))
      << at_bound << " of " << cells << " cell-snapshots at the packing bound";
}

TEST_F(RiserDemo, MeanSolidsFractionFallsWithHeightAboveTheInlet) {
  // Parcels enter at 0.5 m/s and accelerate towards U_g - v_t ~ 4.5 m/s (the drag at the inlet slip
  // of ~4 m/s, Re ~ 30, relaxes them in ~20 ms, i.e. over the lowest ~0.1 m): at a constant solids
  // flux eps_s ~ Gs / (rho_s v_p) falls as they accelerate. Compared: the lowest tenth of the
  // riser (the acceleration zone) against the middle fifth, whole width. (Higher up, the
  // whole-width mean rises again as the wall layer thickens, the core-annulus test below; the
  // core alone keeps falling: docs/riser.md, "Reading B".) Measured with this case over 2.5 s:
  // 1.54 (docs/riser.md, "Pressure profile and momentum balance").
  const int tenth = ny_ / 10;
  const double bottom = Band(0, tenth, 0, nx_);
  const double middle = Band(2 * ny_ / 5, 3 * ny_ / 5, 0, nx_);
  EXPECT_GT(bottom, 1.08 * middle) << "bottom " << bottom << " middle " << middle;
  // The core (central half of the width): its top fifth is no denser than its bottom fifth.
  const int fifth = ny_ / 5;
  const double core_bottom = Band(0, fifth, nx_ / 4, 3 * nx_ / 4);
  const double core_top = Band(ny_ - fifth, ny_, nx_ / 4, 3 * nx_ / 4);
  EXPECT_GT(core_bottom, core_top) << "core bottom " << core_bottom << " core top " << core_top;
}

TEST_F(RiserDemo, WallZoneDenserThanTheCoreCoreAnnulus) {
  // Fig. 8 of the seed paper: the time-mean eps_s is higher near the walls than in the centre.
  // Compared over the upper two thirds of the riser (where the wall layer has formed): the two
  // columns at each wall (4 mm) against the central eight (16 mm). Measured with this case (the
  // literal Table 1 reading, monolayer Eq. 28-29) over 2.5 s: 2.10; with the slab reading C the
  // ratio is 0.26 (docs/riser.md, "Reading C"), so the test separates them.
  const int j0 = ny_ / 3;
  const double wall = 0.5 * (Band(j0, ny_, 0, 2) + Band(j0, ny_, nx_ - 2, nx_));
  const double centre = Band(j0, ny_, nx_ / 2 - 4, nx_ / 2 + 4);
  EXPECT_GT(wall, 1.3 * centre) << "wall " << wall << " centre " << centre;
}

TEST_F(RiserDemo, SolidsMassInEqualsOutPlusAccumulation) {
  const double in = reader_->ReadDoubleAttribute("/mass_balance", "mass_in_kg");
  const double out_top = reader_->ReadDoubleAttribute("/mass_balance", "mass_out_top_kg");
  const double out_bottom = reader_->ReadDoubleAttribute("/mass_balance", "mass_out_bottom_kg");
  const double inside = reader_->ReadDoubleAttribute("/mass_balance", "mass_in_domain_kg");
  ASSERT_GT(in, 0);
  // 1e6 real particles/s of m_p = (pi/6) (1e-4 m)^3 1700 kg/m3 = 8.9012e-10 kg for 2.5 s:
  // 2.2253e-3 kg in.
  EXPECT_NEAR(in, 1e6 * 8.9012e-10 * 2.5, 0.01 * in);
  EXPECT_NEAR(in, out_top + out_bottom + inside, 0.02 * in);
  // The deposited solids fraction holds the same mass as the parcels inside (the deposition
  // kernel folds its weight at the walls, inlet and outlet, so it conserves particle numbers; the
  // writer inverts Eq. 29 cell by cell, and only cells held at the packing bound would differ).
  const double from_eps =
      reader_->ReadDoubleAttribute("/mass_balance", "mass_in_domain_from_eps_s_kg");
  EXPECT_NEAR(from_eps, inside, 0.02 * inside);
}

// ---------------------------------------------------------------------------------------------
// The axial momentum balance of the riser above the acceleration zone (docs/riser.md, "Pressure
// profile and momentum balance"), between the rows at y1 = 0.5 m and y2 = 0.9 m. Per unit area of
// the cross-section (width W, the depth of the depth model), time-mean and lateral-mean:
//   gas:     p(y1) - p(y2) = int S_y dy + int eps_g rho_g g dy + int tau_w / W dy    (Eq. 7)
//   solids:  int S_y dy = int rho_f g dy - phi_f (p(y1) - p(y2)) + int f_sw dy + d(flux)
// with S_y the drag the gas feels (/mean/drag_y), tau_w the gas shear of both walls
// (/mean/wall_shear), rho_f the solids mass per volume that the gas feels (parcels x real
// particles x m_p / (dx dy depth); monolayer depth = d_p, so rho_f = (2/3) a rho_s, not
// eps_s rho_s of Eq. 29), phi_f = rho_f / rho_s the volume the pressure acts on (the particles'
// buoyancy of Eq. 12), f_sw the particles' wall-rebound force (/mean/solids_wall_force) and
// d(flux) the change of the solids' momentum flux. Added, the mixture: the pressure drop is the
// weight of gas and solids as the gas feels them, less the particles' buoyancy, plus the gas and
// solids wall friction.
//
// Tolerances. The pressure drop is a time mean of a correlated series: its 95% CI comes from 10
// batch means of the pressure-tap series (/pressure_taps/p_axial), t_{0.975, 9} = 2.262. On top:
//  - Eq. 7 weights the pressure gradient with eps_g (0.99 here) and the time mean of a product
//    is not the product of the means: at most (1 - min eps_g) of the drop, 1% here;
//  - tau_w is the cell-centre estimate of the solver's corner stress (the wall cells' v and
//    mu_t, not the faces'): a quarter of it;
//  - the mixture: the solids momentum flux change rho_f <v_p>^2 between the ends, measured, and
//    the solids' kinetic stress, of the same order (counted once more).
struct Balance {
  double dp = 0, dp_ci = 0;                   // p(y1) - p(y2) and its 95% CI [Pa]
  double drag = 0, gas_weight = 0, wall = 0;  // int S, int eps rho_g g, int tau_w / W [Pa]
  double solids_weight = 0, buoyancy = 0, solids_wall = 0, flux = 0;  // [Pa]
};

Balance UpperRiserBalance(const store::H5Reader& r) {
  // cases/riser_demo.textproto: Table 1 particles, 100 real particles per parcel, monolayer.
  constexpr double kW = 0.08, kH = 1.0, kD = 1e-4, kRhoS = 1700, kRhoG = 1.2, kG = 9.81;
  constexpr double kRealPerParcel = 100;
  const auto shape = r.Shape("/mean/eps_s");
  const auto ny = static_cast<std::size_t>(shape.at(0)), nx = static_cast<std::size_t>(shape.at(1));
  const double dx = kW / static_cast<double>(nx), dy = kH / static_cast<double>(ny);
  const double mp = kRhoS * std::numbers::pi / 6.0 * kD * kD * kD;
  const double per_parcel = kRealPerParcel * mp / (dx * dy * kD);  // rho_f of one parcel
  const auto eps_s = r.ReadVector("/mean/eps_s");
  const auto parcels = r.ReadVector("/mean/parcels");
  const auto vp = r.ReadVector("/mean/vp_y");
  const auto drag = r.ReadVector("/mean/drag_y");
  const auto p = r.ReadVector("/mean/p_axial");
  const auto tau = r.ReadVector("/mean/wall_shear");
  const auto fsw = r.ReadVector("/mean/solids_wall_force");
  const auto taps = r.ReadVector("/pressure_taps/p_axial");
  const auto j1 = static_cast<std::size_t>(0.5 / dy), j2 = static_cast<std::size_t>(0.9 / dy);
  const auto row_mean = [&](const std::vector<double>& a, std::size_t j) {
    double s = 0;
    for (std::size_t i = 0; i < nx; ++i) s += a[j * nx + i];
    return s / static_cast<double>(nx);
  };
  Balance b;
  b.dp = p[j1] - p[j2];
  // The integrals between the two row centres by the trapezoid rule.
  for (std::size_t j = j1; j <= j2; ++j) {
    const double w = (j == j1 || j == j2) ? 0.5 * dy : dy;
    b.drag += w * row_mean(drag, j);
    b.gas_weight += w * (1.0 - row_mean(eps_s, j)) * kRhoG * kG;
    b.wall += w * tau[j] / kW;
    b.solids_weight += w * per_parcel * row_mean(parcels, j) * kG;
    b.solids_wall += w * fsw[j];
  }
  double phi = 0;
  for (std::size_t j = j1; j <= j2; ++j) phi += per_parcel * row_mean(parcels, j) / kRhoS;
  b.buoyancy = phi / static_cast<double>(j2 - j1 + 1) * b.dp;
  const auto flux = [&](std::size_t j) {
    double s = 0;
    for (std::size_t i = 0; i < nx; ++i) {
      s += per_parcel * parcels[j * nx + i] * vp[j * nx + i] * vp[j * nx + i];
    }
    return s / static_cast<double>(nx);
  };
  b.flux = flux(j2) - flux(j1);
  // 10 batch means of the drop's series.
  const std::size_t samples = taps.size() / ny;
  const std::size_t per_batch = samples / 10;
  std::vector<double> batch(10, 0.0);
  for (std::size_t k = 0; k < 10 * per_batch; ++k) {
    batch[k / per_batch] +=
        (taps[k * ny + j1] - taps[k * ny + j2]) / static_cast<double>(per_batch);
  }
  const double mean = std::accumulate(batch.begin(), batch.end(), 0.0) / 10.0;
  double var = 0;
  for (double x : batch) var += (x - mean) * (x - mean) / 9.0;
  b.dp_ci = 2.262 * std::sqrt(var / 10.0);
  return b;
}

void PrintBalance(const char* what, const Balance& b) {
  std::printf(
      "%s: dp %.1f +- %.1f Pa; gas: drag %.1f + weight %.2f + wall shear %.1f = %.1f; solids: "
      "weight %.1f - buoyancy %.2f + wall %.1f + flux %.1f = %.1f; mixture %.1f\n",
      what, b.dp, b.dp_ci, b.drag, b.gas_weight, b.wall, b.drag + b.gas_weight + b.wall,
      b.solids_weight, b.buoyancy, b.solids_wall, b.flux,
      b.solids_weight - b.buoyancy + b.solids_wall + b.flux,
      b.solids_weight + b.gas_weight + b.wall - b.buoyancy + b.solids_wall);
}

TEST_F(RiserDemo, UpperRiserPressureDropCarriesDragWeightAndWallFriction) {
  const Balance b = UpperRiserBalance(*reader_);
  PrintBalance("cfl 0.5", b);
  ASSERT_GT(b.dp, 0.0);
  const double eps_term = 0.01 * b.dp, wall_term = 0.25 * b.wall;
  // Gas, Eq. 7: the drop carries the drag the gas feels.
  const double gas = b.drag + b.gas_weight + b.wall;
  EXPECT_NEAR(b.dp, gas, b.dp_ci + eps_term + wall_term);
  // Mixture: the weight of solids and gas as the gas feels them, less the buoyancy, plus both
  // wall frictions.
  const double mixture = b.solids_weight + b.gas_weight + b.wall - b.buoyancy + b.solids_wall;
  EXPECT_NEAR(b.dp, mixture, b.dp_ci + eps_term + wall_term + 2.0 * std::abs(b.flux));
  // The weight alone does not carry the drop: the solids' wall rebounds take a real share.
  EXPECT_GT(b.solids_wall, 0.0);
}

TEST_F(RiserDemo, UpperRiserPressureDropAgreesAtHalfTheStep) {
  // The fixture RiserDemo.RunHalfStep writes it beside the demo's result.
  const std::filesystem::path path =
      std::filesystem::path(std::getenv("RISER_DEMO_RESULT")).parent_path() / "demo_half_step.h5";
  ASSERT_TRUE(std::filesystem::exists(path)) << path << ": the half-step run left no result";
  const store::H5Reader half(path.string());
  const Balance a = UpperRiserBalance(*reader_);
  const Balance b = UpperRiserBalance(half);
  PrintBalance("cfl 0.5", a);
  PrintBalance("cfl 0.25", b);
  // Two independent time means (different step sequences decorrelate the trajectories): their
  // difference within the combined 95% CI.
  EXPECT_NEAR(a.dp, b.dp, std::sqrt(a.dp_ci * a.dp_ci + b.dp_ci * b.dp_ci));
}

}  // namespace
}  // namespace riser
