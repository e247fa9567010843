// Derived quantities against hand arithmetic (the numbers the README's Table 1 reading quotes).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <tuple>

#include "casespec/derived.h"
#include "casespec/translate.h"
#include "casespec_test_util.h"

namespace riser::casespec {
namespace {

using testing::LoadExample;

TEST(DerivedQuantities, Table1SlabReadingGivesPaperSolidsFlux) {
  // m_p = (pi/6) (1e-4)^3 1700 = 8.9012e-10 kg; 1e6 parcels/s x 100 = 1e8 particles/s
  // -> 0.089012 kg/s; over 0.08 m x 0.02225 m = 1.78e-3 m2: Gs = 50.007 kg/m2s (Fig. 21: 50).
  // Inlet eps_s = Gs / (rho_s v_in) = 50.007 / 1700 = 0.029416.
  const auto p = ToSolverParams(LoadExample("riser_table1"));
  const Derived d = Derive(p);
  const double m_p = std::numbers::pi / 6.0 * 1e-12 * 1700;
  EXPECT_NEAR(d.particle_mass_kg, m_p, 1e-22);
  EXPECT_DOUBLE_EQ(d.real_particles_per_s, 1e8);
  EXPECT_NEAR(d.solids_mass_flow_kg_s, 1e8 * m_p, 1e-12);
  EXPECT_NEAR(d.solids_flux_kg_m2_s, 50.0066, 1e-3);
  EXPECT_NEAR(d.inlet_eps_s, 50.0066 / 1700.0, 1e-6);
  // Dilute estimate: transport velocity 4.9 - 0.41812 = 4.48188 m/s; residence 1 / 4.48188 =
  // 0.22312 s; 1e6 x 0.22312 = 2.2312e5 parcels; mean eps_s = 50.0066 / (1700 x 4.48188) =
  // 0.006563.
  EXPECT_NEAR(d.terminal_velocity_m_s, 0.41812, 1e-5);
  EXPECT_NEAR(d.parcels_in_domain, 2.2312e5, 10);
  EXPECT_NEAR(d.mean_eps_s, 0.006563, 1e-5);
  // Stokes tau_p = 1700 (1e-4)^2 / (18 x 1.5e-5) = 0.062963 s. Mach = 4.9 / sqrt(1.4 x 287 x 300)
  // = 4.9 / 347.19 = 0.014113.
  EXPECT_NEAR(d.tau_p_stokes_s, 0.062963, 1e-6);
  EXPECT_NEAR(d.mach, 0.014113, 1e-6);
}

TEST(DerivedQuantities, MonolayerReadingOfTable1ParcelsOverfillsTheInlet) {
  // Eq. (28)-(29) with 1e8 particles/s: disk area flux 1e8 x (pi/4)(1e-4)^2 = 0.7854 m2/s over
  // 0.08 m x 1 m/s: 2D area fraction 9.82 > 1, i.e. impossible; the 3D value from Eq. (29),
  // 0.85738 x 9.82^1.5 = 26.4, is far above packing.
  auto c = LoadExample("riser_table1");
  c.mutable_geometry()->set_depth_model(riser::v1::MONOLAYER);
  c.mutable_geometry()->set_depth_m(0);
  const Derived d = Derive(ToSolverParams(c));
  EXPECT_NEAR(d.inlet_eps_s, 0.8573827581 * std::pow(9.8175, 1.5), 0.05);
  // Gs with depth d: 0.089012 / (0.08 x 1e-4) = 11127 kg/m2s.
  EXPECT_NEAR(d.solids_flux_kg_m2_s, 11126.5, 1.0);
}

TEST(DerivedQuantities, MonolayerReadingOfRealParticlesIsTooDilute) {
  // 1e6 real particles/s (1e4 parcels of 100): disk area flux 7.854e-3 m2/s; in the dilute riser
  // at 4.48188 m/s over 0.08 m: a = 0.021905; Eq. (29): 0.85738 x a^1.5 = 0.0027796, an order
  // below the paper's time-averaged 0.01-0.05. Gs = 8.9012e-4 / (0.08 x 1e-4) = 111.27 kg/m2s.
  auto c = LoadExample("riser_table1");
  c.mutable_geometry()->set_depth_model(riser::v1::MONOLAYER);
  c.mutable_geometry()->set_depth_m(0);
  c.mutable_parcels()->set_inflow_rate(1e6);
  c.mutable_parcels()->set_inflow_counts(riser::v1::REAL_PARTICLES_PER_S);
  const auto p = ToSolverParams(c);
  EXPECT_DOUBLE_EQ(p.inflow_parcels_per_s, 1e4);
  const Derived d = Derive(p);
  EXPECT_NEAR(d.solids_flux_kg_m2_s, 111.265, 0.01);
  const double a = 1e6 * 0.25 * std::numbers::pi * 1e-8 / (0.08 * 4.48188);
  EXPECT_NEAR(d.mean_eps_s, 0.8573827581 * std::pow(a, 1.5), 1e-7);
  EXPECT_NEAR(d.mean_eps_s, 0.00278, 1e-5);
}

TEST(DerivedQuantities, BoxCollisionEstimateFollowsEq2) {
  // 10 mm x 10 mm x 1 mm at eps_s = 0.05: 0.05 x 1e-7 m3 / 5.23599e-13 m3 = 9549.3 particles.
  // g0(0.05) = 1 / (1 - (0.05/0.63)^(1/3)) = 1.75360; n = 0.05 / 5.23599e-13 = 9.5493e10 /m3;
  // <|g|> = sqrt(pi 0.01) = 0.177245 m/s; f = n pi d^2 g0 <|g|> = 932.45 /s; P = f dt = 0.093245.
  const Derived d = Derive(ToSolverParams(LoadExample("box_cooling")));
  EXPECT_NEAR(d.parcels_in_domain, 9549.3, 0.1);
  EXPECT_NEAR(d.g0, 1.75360, 1e-5);
  EXPECT_NEAR(d.collision_frequency_hz, 932.45, 0.01);
  EXPECT_NEAR(d.max_collision_probability, 0.093245, 1e-6);
}

TEST(DerivedQuantities, ChannelReynoldsAndCfl) {
  // Re = 1.2 x 0.05 x 0.01 / 1.5e-5 = 40. CFL at dt_max = 5e-3 over the smaller cell side
  // dx = 0.01 / 16 = 0.625 mm: 1.5 x 0.05 x 5e-3 / 6.25e-4 = 0.6.
  const Derived d = Derive(ToSolverParams(LoadExample("gas_channel")));
  EXPECT_NEAR(d.gas_reynolds, 40.0, 1e-9);
  EXPECT_NEAR(d.cfl, 0.6, 1e-9);
}

TEST(ProbeEstimates, DemoCellProbeRestsOnTwoParcelsPerSample) {
  // riser_demo: 1e6 real particles/s / 100 = 1e4 parcels/s; transport velocity 4.9 - 0.41812 =
  // 4.48188 m/s, residence 1 m / 4.48188 m/s = 0.223121 s: 2231.21 parcels in 0.08 m x 1 m.
  // A default probe's window is its cell, 2 mm x 6.6667 mm = 1.33333e-5 m2 = 1.66667e-4 of the
  // domain: 0.371868 parcels at an instant. The box-car over T = 1 / 133.12 Hz = 7.51202 ms also
  // sees the parcels crossing the cell: v T = 0.0336680 m, (dy + v T) / dy = 6.05020, so
  // 0.371868 x 6.05020 = 2.24987 parcels per sample. INSTANTANEOUS: 0.371868.
  auto c = LoadExample("riser_demo");
  c.clear_probes();  // the default probes
  auto p = ToSolverParams(c);
  const Derived d = Derive(p);
  const auto e = EstimateProbes(p, d);
  ASSERT_EQ(e.size(), 10u);
  for (const auto& x : e) {
    EXPECT_NEAR(x.window_area_m2, 1.33333e-5, 1e-10) << x.name;
    EXPECT_NEAR(x.mean_parcels, 0.371868, 2e-6) << x.name;
    EXPECT_NEAR(x.effective_parcels, 2.24987, 2e-5) << x.name;
    EXPECT_LT(x.effective_parcels, kMinProbeParcels);
  }
  EXPECT_EQ(e[0].name, "centre_y10");
  p.probes[0].averaging = solver::ProbeAveraging::kInstantaneous;
  EXPECT_NEAR(EstimateProbes(p, d)[0].effective_parcels, 0.371868, 2e-6);
}

TEST(ProbeEstimates, RectangleAndDiscSweepTheirArea) {
  // The demo's 2231.21 parcels in 0.08 m2 (27891 per m2), v T = 0.0336680 m as above.
  // Rectangle 20 mm x 50 mm: 1e-3 m2 holds 27.8901 parcels; swept area 1e-3 + 0.02 x 0.033668 m2,
  // i.e. x (1 + 0.033668 / 0.05) = x 1.67336: 46.6701 per sample.
  // Disc r = 5 mm: pi r^2 = 7.85398e-5 m2 holds 2.19048; swept area pi r^2 + 2 r v T, i.e.
  // x (1 + 0.01 x 0.033668 / 7.85398e-5) = x 5.28674: 11.5805 per sample.
  auto c = LoadExample("riser_demo");
  c.clear_probes();
  for (const auto& [name, w, h, r] :
       {std::tuple{"rect", 0.02, 0.05, 0.0}, std::tuple{"disc", 0.0, 0.0, 0.005}}) {
    auto* pr = c.add_probes();
    pr->set_name(name);
    pr->set_x_m(0.04);
    pr->set_y_m(0.5);
    pr->set_width_m(w);
    pr->set_height_m(h);
    pr->set_radius_m(r);
  }
  const auto p = ToSolverParams(c);
  const auto e = EstimateProbes(p, Derive(p));
  ASSERT_EQ(e.size(), 2u);
  EXPECT_NEAR(e[0].window_area_m2, 1e-3, 1e-15);
  EXPECT_NEAR(e[0].mean_parcels, 27.8901, 1e-3);
  EXPECT_NEAR(e[0].effective_parcels, 46.6701, 1e-3);
  EXPECT_NEAR(e[1].window_area_m2, std::numbers::pi * 2.5e-5, 1e-15);
  EXPECT_NEAR(e[1].mean_parcels, 2.19048, 1e-4);
  EXPECT_NEAR(e[1].effective_parcels, 11.5805, 1e-3);
}

TEST(ProbeEstimates, OnlyARiserHasThem) {
  const auto p = ToSolverParams(LoadExample("box_cooling"));
  EXPECT_TRUE(EstimateProbes(p, Derive(p)).empty());
}

TEST(SceneDefaults, EachSceneSwitchesOnOnlyWhatItNeeds) {
  const auto riser = ToSolverParams(LoadExample("riser_table1")).models;
  EXPECT_TRUE(riser.gas_solve && riser.les && riser.two_way_coupling && riser.rotation);
  EXPECT_EQ(riser.collisions, solver::CollisionScheme::kModifiedNanbu);
  const auto box = ToSolverParams(LoadExample("box_cooling")).models;
  EXPECT_FALSE(box.gas_solve || box.les || box.two_way_coupling);
  EXPECT_EQ(box.collisions, solver::CollisionScheme::kModifiedNanbu);
  const auto single = ToSolverParams(LoadExample("single_parcel")).models;
  EXPECT_FALSE(single.gas_solve || single.two_way_coupling);
  EXPECT_EQ(single.collisions, solver::CollisionScheme::kNone);
  const auto channel = ToSolverParams(LoadExample("gas_channel")).models;
  EXPECT_TRUE(channel.gas_solve);
  EXPECT_FALSE(channel.les || channel.two_way_coupling);
  EXPECT_EQ(channel.collisions, solver::CollisionScheme::kNone);
}

TEST(CaseTranslation, RiserGetsDefaultProbesAtCentreAndWall) {
  auto c = LoadExample("riser_table1");
  c.clear_probes();  // a riser case without probes
  const auto p = ToSolverParams(c);
  ASSERT_EQ(p.probes.size(), 10u);
  EXPECT_EQ(p.probes[0].name, "centre_y10");
  EXPECT_DOUBLE_EQ(p.probes[0].x_m, 0.04);
  EXPECT_DOUBLE_EQ(p.probes[1].x_m, 0.001);  // first cell centre off the wall: dx / 2 = 1 mm
  EXPECT_DOUBLE_EQ(p.probes[9].y_m, 0.9);
  for (const auto& pr : p.probes) {
    EXPECT_EQ(pr.window, solver::ProbeWindow::kCell) << pr.name;
    EXPECT_EQ(pr.averaging, solver::ProbeAveraging::kSampleInterval) << pr.name;
  }
}

TEST(CaseTranslation, ProbeWindowFollowsTheFieldsSet) {
  // riser_table1: dx = 0.08 m / 40 = 2 mm, dy = 1 m / 150 = 6.6667 mm.
  auto c = LoadExample("riser_table1");
  c.clear_probes();
  const auto add = [&](const char* name, double w, double h, double r) {
    auto* pr = c.add_probes();
    pr->set_name(name);
    pr->set_x_m(0.04);
    pr->set_y_m(0.5);
    pr->set_width_m(w);
    pr->set_height_m(h);
    pr->set_radius_m(r);
    return pr;
  };
  add("cell", 0, 0, 0);
  add("rect", 0.02, 0.03, 0);
  add("wide", 0.02, 0, 0);
  add("tall", 0, 0.03, 0)->set_averaging(riser::v1::INSTANTANEOUS);
  add("disc", 0, 0, 0.005)->set_averaging(riser::v1::SAMPLE_INTERVAL);
  const auto p = ToSolverParams(c);
  ASSERT_EQ(p.probes.size(), 5u);  // explicit probes replace the defaults
  EXPECT_EQ(p.probes[0].window, solver::ProbeWindow::kCell);
  EXPECT_EQ(p.probes[1].window, solver::ProbeWindow::kRectangle);
  EXPECT_DOUBLE_EQ(p.probes[1].width_m, 0.02);
  EXPECT_DOUBLE_EQ(p.probes[1].height_m, 0.03);
  EXPECT_EQ(p.probes[2].window, solver::ProbeWindow::kRectangle);
  EXPECT_DOUBLE_EQ(p.probes[2].width_m, 0.02);
  EXPECT_DOUBLE_EQ(p.probes[2].height_m, 1.0 / 150);
  EXPECT_EQ(p.probes[3].window, solver::ProbeWindow::kRectangle);
  EXPECT_DOUBLE_EQ(p.probes[3].width_m, 0.002);
  EXPECT_DOUBLE_EQ(p.probes[3].height_m, 0.03);
  EXPECT_EQ(p.probes[3].averaging, solver::ProbeAveraging::kInstantaneous);
  EXPECT_EQ(p.probes[4].window, solver::ProbeWindow::kDisc);
  EXPECT_DOUBLE_EQ(p.probes[4].radius_m, 0.005);
  EXPECT_EQ(p.probes[4].averaging, solver::ProbeAveraging::kSampleInterval);
  EXPECT_EQ(p.probes[0].averaging, solver::ProbeAveraging::kSampleInterval);  // unset
}

}  // namespace
}  // namespace riser::casespec
