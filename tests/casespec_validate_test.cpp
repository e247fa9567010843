// Validation: every example case is valid, and every rule has a bad case whose message is checked.
#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>
#include <vector>

#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "casespec_test_util.h"

namespace riser::casespec {
namespace {

using riser::v1::Case;
using testing::LoadExample;

const std::vector<std::string> kExamples = {"riser_table1", "riser_demo", "box_cooling",
                                            "single_parcel", "gas_channel"};

TEST(CaseValidation, EveryExampleCaseIsValid) {
  for (const auto& name : kExamples) {
    const auto v = Validate(LoadExample(name));
    EXPECT_TRUE(v.empty()) << name << ": " << (v.empty() ? "" : v[0].ToString());
  }
}

TEST(CaseValidation, MessageNamesFieldValueRuleAndReason) {
  auto c = LoadExample("riser_table1");
  ASSERT_TRUE(ApplyOverride(c, "particles.diameter_m=-0.0001").empty());
  const auto v = Validate(c);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v[0].ToString(),
            "particles.diameter_m = -0.0001: must be > 0 (a particle has a positive size; above "
            "10 mm is not a CFB solid)");
}

TEST(CaseValidation, NotANumberFailsItsRange) {
  auto c = LoadExample("riser_table1");
  ASSERT_TRUE(ApplyOverride(c, "gas.viscosity_pa_s=nan").empty());
  const auto v = Validate(c);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v[0].path, "gas.viscosity_pa_s");
  EXPECT_EQ(v[0].value, "nan");
}

TEST(CaseValidation, AllErrorsAreListedNotJustTheFirst) {
  auto c = LoadExample("riser_table1");
  ASSERT_TRUE(ApplyOverride(c, "particles.restitution=1.5").empty());
  ASSERT_TRUE(ApplyOverride(c, "grid.nx=0").empty());
  ASSERT_TRUE(ApplyOverride(c, "time.end_s=-1").empty());
  EXPECT_GE(Validate(c).size(), 3u);
}

// One bad case per rule: the base example, the overrides (and an optional edit), the rule id that
// must fire and a fragment of its message.
struct BadCase {
  std::string base;
  std::vector<std::string> overrides;
  std::string rule_id;
  std::string message;  // must appear in Violation::ToString()
  std::function<void(Case&)> edit = nullptr;
};

void AddProbe(Case& c, const std::string& name, double x, double y) {
  auto* p = c.add_probes();
  p->set_name(name);
  p->set_x_m(x);
  p->set_y_m(y);
}

// A probe with a window: width and height (a rectangle) or radius (a disc); 0 leaves a size unset.
void AddWindow(Case& c, const std::string& name, double x, double y, double width, double height,
               double radius) {
  auto* p = c.add_probes();
  p->set_name(name);
  p->set_x_m(x);
  p->set_y_m(y);
  p->set_width_m(width);
  p->set_height_m(height);
  p->set_radius_m(radius);
}

std::vector<BadCase> BadCases() {
  const std::string R = "riser_table1", B = "box_cooling", S = "single_parcel", C = "gas_channel";
  return {
      {R, {"name=bad name!"}, "name.format", "name = \"bad name!\": must be 1-64 characters"},
      {R, {"scene=SCENE_UNSPECIFIED"}, "scene.set", "scene = SCENE_UNSPECIFIED: must be RISER"},
      {R, {"geometry.width_m=0"}, "geometry.width_m.min", "geometry.width_m = 0: must be > 0"},
      {R, {"geometry.width_m=20"}, "geometry.width_m.max", "geometry.width_m = 20: must be <= 10"},
      {R, {"geometry.height_m=-1"}, "geometry.height_m.min", "geometry.height_m = -1: must be > 0"},
      {R, {"geometry.height_m=200"}, "geometry.height_m.max", "must be <= 100"},
      {R, {"geometry.depth_m=0"}, "geometry.depth_m.min", "geometry.depth_m = 0: must be > 0"},
      {R, {"geometry.depth_m=11"}, "geometry.depth_m.max", "geometry.depth_m = 11: must be <= 10"},
      {R,
       {"geometry.depth_model=MONOLAYER"},
       "geometry.depth_m.unused",
       "geometry.depth_m = 0.02225: must be 0 (unset) with depth_model MONOLAYER"},
      {R, {"grid.nx=0"}, "grid.nx.min", "grid.nx = 0: must be >= 1"},
      {R, {"grid.nx=5000"}, "grid.nx.max", "grid.nx = 5000: must be <= 4096"},
      {R, {"grid.ny=0"}, "grid.ny.min", "grid.ny = 0: must be >= 1"},
      {R, {"grid.ny=20000"}, "grid.ny.max", "grid.ny = 20000: must be <= 16384"},
      {R,
       {"grid.nx=4000", "grid.ny=2000"},
       "grid.cells",
       "grid.nx x grid.ny = 8000000: must be <= 4e6"},
      {R, {"grid.subcells_x=0"}, "grid.subcells_x.min", "grid.subcells_x = 0: must be >= 1"},
      {R, {"grid.subcells_x=100"}, "grid.subcells_x.max", "grid.subcells_x = 100: must be <= 64"},
      {R, {"grid.subcells_y=0"}, "grid.subcells_y.min", "grid.subcells_y = 0: must be >= 1"},
      {R, {"grid.subcells_y=65"}, "grid.subcells_y.max", "grid.subcells_y = 65: must be <= 64"},
      // dx / 30 = 2 mm / 30 = 0.067 mm < d = 0.1 mm.
      {R, {"grid.subcells_x=30"}, "grid.subcells_x.fit", "must be >= the diameter 0.0001"},
      // dy / 40 = 6.67 mm / 40 = 0.167 mm < d = 0.2 mm.
      {R,
       {"grid.subcells_y=40", "particles.diameter_m=0.0002"},
       "grid.subcells_y.fit",
       "must be >= the diameter 0.0002"},
      {R,
       {"particles.diameter_m=-0.0001"},
       "particles.diameter_m.min",
       "particles.diameter_m = -0.0001: must be > 0"},
      {R, {"particles.diameter_m=0.02"}, "particles.diameter_m.max", "must be <= 0.01"},
      {R, {"particles.density_kg_m3=0"}, "particles.density_kg_m3.min", "must be > 0"},
      {R, {"particles.density_kg_m3=30000"}, "particles.density_kg_m3.max", "must be <= 25000"},
      // 50 / 1.2 = 42 < 100.
      {R,
       {"particles.density_kg_m3=50"},
       "particles.density_kg_m3.ratio",
       "must be >= 100 x gas.density_kg_m3 (120)"},
      {R, {"particles.restitution=-0.1"}, "particles.restitution.min", "must be >= 0"},
      {R,
       {"particles.restitution=1.1"},
       "particles.restitution.max",
       "particles.restitution = 1.1: must be <= 1"},
      {R,
       {"particles.tangential_restitution=-1.5"},
       "particles.tangential_restitution.min",
       "must be >= -1"},
      {R,
       {"particles.tangential_restitution=1.5"},
       "particles.tangential_restitution.max",
       "must be <= 1"},
      {R, {"particles.friction=-0.1"}, "particles.friction.min", "must be >= 0"},
      {R, {"particles.friction=3"}, "particles.friction.max", "must be <= 2"},
      {R, {"particles.wall_restitution=-0.1"}, "particles.wall_restitution.min", "must be >= 0"},
      {R, {"particles.wall_restitution=1.1"}, "particles.wall_restitution.max", "must be <= 1"},
      {R,
       {"particles.wall_tangential_restitution=-0.1"},
       "particles.wall_tangential_restitution.min",
       "must be >= 0"},
      {R,
       {"particles.wall_tangential_restitution=1.1"},
       "particles.wall_tangential_restitution.max",
       "must be <= 1"},
      {R, {"particles.max_packing=-0.1"}, "particles.max_packing.min", "must be >= 0"},
      {R, {"particles.max_packing=0.8"}, "particles.max_packing.max", "must be <= 0.7405"},
      {R, {"gas.density_kg_m3=0"}, "gas.density_kg_m3.min", "gas.density_kg_m3 = 0: must be > 0"},
      {R, {"gas.density_kg_m3=2000"}, "gas.density_kg_m3.max", "must be <= 1000"},
      {R, {"gas.viscosity_pa_s=0"}, "gas.viscosity_pa_s.min", "must be > 0"},
      {R, {"gas.viscosity_pa_s=2"}, "gas.viscosity_pa_s.max", "must be <= 1"},
      {R, {"gas.temperature_k=0"}, "gas.temperature_k.min", "must be > 0"},
      {R, {"gas.temperature_k=6000"}, "gas.temperature_k.max", "must be <= 5000"},
      {R, {"gas.les_cv=-1"}, "gas.les_cv.min", "must be >= 0"},
      {R, {"gas.les_cv=2"}, "gas.les_cv.max", "must be <= 1"},
      {R, {"gas.gravity_m_s2=-9.81"}, "gas.gravity_m_s2.min", "must be >= 0"},
      {R, {"gas.gravity_m_s2=200"}, "gas.gravity_m_s2.max", "must be <= 100"},
      {R, {"gas.superficial_velocity_m_s=0"}, "gas.superficial_velocity_m_s.min", "must be > 0"},
      {R,
       {"gas.superficial_velocity_m_s=200"},
       "gas.superficial_velocity_m_s.max",
       "must be <= 100"},
      {R, {"gas.outlet_pressure_pa=0"}, "gas.outlet_pressure_pa.min", "must be > 0"},
      {R, {"gas.outlet_pressure_pa=1e9"}, "gas.outlet_pressure_pa.max", "must be <= 100000000"},
      {S,
       {"gas.superficial_velocity_m_s=1"},
       "gas.superficial_velocity_m_s.still",
       "must be 0 in SINGLE_PARCEL"},
      // Re = 1.2 * 10 * 0.01 / 1.5e-5 = 8000.
      {C,
       {"gas.superficial_velocity_m_s=10"},
       "gas.superficial_velocity_m_s.laminar",
       "Reynolds number rho U W / mu < 1000 (here 8000)"},
      // Terminal velocity of a Table 1 particle is 0.418 m/s > 0.3 m/s.
      {R,
       {"gas.superficial_velocity_m_s=0.3"},
       "gas.superficial_velocity_m_s.transport",
       "must exceed the terminal velocity 0.418"},
      {R, {"parcels.real_per_parcel=0.5"}, "parcels.real_per_parcel.min", "must be >= 1"},
      {R, {"parcels.real_per_parcel=1e16"}, "parcels.real_per_parcel.max", "must be <= 1e+15"},
      {R, {"parcels.inflow_rate=0"}, "parcels.inflow_rate.min", "must be > 0"},
      {R, {"parcels.inflow_rate=1e13"}, "parcels.inflow_rate.max", "must be <= 1e+12"},
      {R, {"parcels.inlet_velocity_m_s=0"}, "parcels.inlet_velocity_m_s.min", "must be > 0"},
      {R, {"parcels.inlet_velocity_m_s=200"}, "parcels.inlet_velocity_m_s.max", "must be <= 100"},
      {R, {"parcels.inflow_rate=2e8"}, "parcels.inflow_rate.parcels", "must give <= 1e8 parcels/s"},
      // 3e7 parcels/s x 100 x 8.9e-10 kg / (0.08 m x 0.02225 m) = 1500 kg/m2s;
      // / (1700 kg/m3 x 1 m/s) = 0.88 > 0.63.
      {R,
       {"parcels.inflow_rate=3e7"},
       "parcels.inlet_packing",
       "gives an inlet solids fraction 0.88"},
      // Ug = 0.5 m/s leaves 0.082 m/s transport: 12.2 s residence x 1e7 parcels/s = 1.2e8.
      {R,
       {"gas.superficial_velocity_m_s=0.5", "parcels.inflow_rate=1e7"},
       "parcels.capacity",
       "parcels in the riser; must be <= 5e7"},
      {B, {"models.les=true"}, "models.les.needs_gas", "models.les = true: needs models.gas_solve"},
      {B,
       {"models.two_way_coupling=true"},
       "models.two_way_coupling.needs_gas",
       "needs models.gas_solve = true"},
      {S,
       {"models.collisions=NTC"},
       "models.collisions.scene",
       "models.collisions = NTC: must be COLLISIONS_NONE or unset in SINGLE_PARCEL"},
      {C,
       {"models.two_way_coupling=true"},
       "models.two_way_coupling.scene",
       "must be false or unset in GAS_CHANNEL"},
      {R,
       {"models.gas_solve=false", "models.les=false", "models.two_way_coupling=false"},
       "models.gas_solve.riser",
       "must be true or unset in RISER"},
      {R, {"time.end_s=0"}, "time.end_s.min", "time.end_s = 0: must be > 0"},
      {R, {"time.end_s=2e5"}, "time.end_s.max", "must be <= 100000"},
      {R,
       {},
       "time.step.set",
       "time.step = unset: must set time.fixed_dt_s or time.adaptive",
       [](Case& c) { c.mutable_time()->clear_step(); }},
      {R, {"time.adaptive.cfl=0"}, "time.adaptive.cfl.min", "must be > 0"},
      {R, {"time.adaptive.cfl=1.5"}, "time.adaptive.cfl.max", "must be <= 1"},
      {R, {"time.adaptive.dt_min_s=0"}, "time.adaptive.dt_min_s.min", "must be > 0"},
      {R, {"time.adaptive.dt_min_s=2"}, "time.adaptive.dt_min_s.max", "must be <= 1"},
      {R, {"time.adaptive.dt_max_s=0"}, "time.adaptive.dt_max_s.min", "must be > 0"},
      {R, {"time.adaptive.dt_max_s=2"}, "time.adaptive.dt_max_s.max", "must be <= 1"},
      {R,
       {"time.adaptive.dt_min_s=1e-3"},
       "time.adaptive.dt_order",
       "time.adaptive.dt_max_s = 0.0002: must be >= time.adaptive.dt_min_s (0.001)"},
      {R, {"time.fixed_dt_s=0"}, "time.fixed_dt_s.min", "time.fixed_dt_s = 0: must be > 0"},
      {R, {"time.fixed_dt_s=2"}, "time.fixed_dt_s.max", "must be <= 1"},
      // CFL = 1.5 x 4.9 m/s x 0.01 s / 2 mm = 36.75.
      {R,
       {"time.fixed_dt_s=0.01", "time.sample_rate_hz=50"},
       "time.fixed_dt_s.cfl",
       "gives a CFL number 36.75"},
      // Explicit Euler at the Table 1 terminal slip (Re_t = 3.34): 2 m / f'(w_t) = 1.1351 tau_p
      // with tau_p = rho_s d^2 / (18 mu) = 0.062963 s, i.e. 0.07147 s < 0.1 s
      // (tests/parcel_drag_test.cpp bisects the same boundary).
      {S,
       {"models.drag_integration=EXPLICIT_EULER", "time.fixed_dt_s=0.1", "time.sample_rate_hz=10"},
       "models.drag_integration.step",
       "models.drag_integration = EXPLICIT_EULER: needs the time step 0.1 s (time.fixed_dt_s) "
       "<= 2 m / f'(w_t) = 0.0714"},
      {R, {"time.sample_rate_hz=0"}, "time.sample_rate_hz.min", "must be > 0"},
      {R, {"time.sample_rate_hz=2e6"}, "time.sample_rate_hz.max", "must be <= 1000000"},
      // 1 / 20 kHz = 5e-5 s < the fixed 1e-4 s step of the box.
      {B,
       {"time.sample_rate_hz=20000"},
       "time.sample_rate_hz.step",
       "the sampling interval 1/rate must be >= the smallest step 0.0001 s"},
      {R,
       {"time.averaging_start_s=20"},
       "time.averaging_start_s.before_end",
       "time.averaging_start_s = 20: must be in [0, time.end_s = 12)"},
      {B, {"box.eps_s=0"}, "box.eps_s.min", "box.eps_s = 0: must be > 0"},
      {B, {"box.eps_s=0.7"}, "box.eps_s.packing", "must be below the packing limit 0.63"},
      {B,
       {"box.granular_temperature_m2_s2=0"},
       "box.granular_temperature_m2_s2.min",
       "must be > 0"},
      {B,
       {"box.granular_temperature_m2_s2=2e4"},
       "box.granular_temperature_m2_s2.max",
       "must be <= 10000"},
      // 9549 real particles / 1e6 per parcel = 0.0095 parcels.
      {B, {"parcels.real_per_parcel=1e6"}, "box.parcels", "parcels; must be in [2, 5e7]"},
      {S,
       {"release.x_m=0.09"},
       "release.x_m.inside",
       "release.x_m = 0.09: must be inside (0, 0.08)"},
      {S, {"release.y_m=1.5"}, "release.y_m.inside", "release.y_m = 1.5: must be inside (0, 1)"},
      {S, {"release.u_m_s=200"}, "release.u_m_s.max", "|u| must be <= 100 m/s"},
      {S, {"release.v_m_s=-200"}, "release.v_m_s.max", "|v| must be <= 100 m/s"},
      {R,
       {},
       "probes.name.format",
       "probes[0].name = \"\": must be 1-64 characters",
       [](Case& c) { AddProbe(c, "", 0.04, 0.5); }},
      {R,
       {},
       "probes.name.unique",
       "probes[1].name = \"p\": must be unique",
       [](Case& c) {
         AddProbe(c, "p", 0.04, 0.5);
         AddProbe(c, "p", 0.04, 0.6);
       }},
      {R,
       {},
       "probes.x_m.inside",
       "probes[0].x_m = 0.1: must be inside the domain (0, 0.08)",
       [](Case& c) { AddProbe(c, "p", 0.1, 0.5); }},
      {R,
       {},
       "probes.y_m.inside",
       "probes[0].y_m = 0: must be inside the domain (0, 1)",
       [](Case& c) { AddProbe(c, "p", 0.04, 0.0); }},
      {R,
       {},
       "probes.width_m.min",
       "probes[0].width_m = -0.01: must be >= 0",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, -0.01, 0, 0); }},
      {R,
       {},
       "probes.height_m.min",
       "probes[0].height_m = -0.01: must be >= 0",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0, -0.01, 0); }},
      {R,
       {},
       "probes.radius_m.min",
       "probes[0].radius_m = -0.005: must be >= 0",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0, 0, -0.005); }},
      {R,
       {},
       "probes.window.shape",
       "probes[0].radius_m = 0.005: must be 0 when width_m or height_m is set (a window is a disc "
       "or a rectangle, not both)",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0.01, 0, 0.005); }},
      {R,
       {},
       "probes.width_m.max",
       "probes[0].width_m = 0.1: must be <= geometry.width_m = 0.08 (a window wider than the "
       "riser)",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0.1, 0.01, 0); }},
      {R,
       {},
       "probes.height_m.max",
       "probes[0].height_m = 1.5: must be <= geometry.height_m = 1",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0.01, 1.5, 0); }},
      {R,
       {},
       "probes.radius_m.max",
       "probes[0].radius_m = 0.05: 2 radius_m must be <= geometry.width_m = 0.08",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.5, 0, 0, 0.05); }},
      // A 10 mm wide window centred 1 mm off the wall: [0.001 - 0.005, 0.001 + 0.005] m.
      {R,
       {},
       "probes.x_m.window",
       "probes[1].x_m = 0.001: the window [-0.004, 0.006] m must lie inside the riser [0, 0.08] m "
       "(move the probe or narrow the window)",
       [](Case& c) {
         AddWindow(c, "centre", 0.04, 0.5, 0.01, 0.01, 0);
         AddWindow(c, "wall", 0.001, 0.5, 0.01, 0.01, 0);
       }},
      // A disc of radius 10 mm centred 5 mm above the inlet.
      {R,
       {},
       "probes.y_m.window",
       "probes[0].y_m = 0.005: the window [-0.005, 0.015] m must lie inside the riser [0, 1] m",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.005, 0, 0, 0.01); }},
      // A 20 mm wide window whose height is the cell's, dy = 1 m / 150 = 6.667 mm, at the top.
      {R,
       {},
       "probes.y_m.window",
       "probes[0].y_m = 0.998: the window [0.9946666667, 1.001333333] m must lie inside",
       [](Case& c) { AddWindow(c, "p", 0.04, 0.998, 0.02, 0, 0); }},
      // 1 / 10 kHz = 1e-4 s: above dt_min = 1e-7 s but below dt_max = 2e-4 s; the default probes
      // (the example's are cleared: the edit is empty) and an explicit probe average over the
      // sample interval.
      {R,
       {"time.sample_rate_hz=10000"},
       "probes.averaging.step",
       "probes = unset (default probes, SAMPLE_INTERVAL): needs the sample interval "
       "1/time.sample_rate_hz = 0.0001 s >= the step 0.0002 s (time.adaptive.dt_max_s) (an "
       "averaging time shorter than the step",
       [](Case&) {}},  // no probes: the default ones
      {R,
       {"time.sample_rate_hz=10000"},
       "probes.averaging.step",
       "probes[0].averaging = unset (SAMPLE_INTERVAL): needs the sample interval",
       [](Case& c) { AddProbe(c, "p", 0.04, 0.5); }},
      {R, {"output.snapshot_interval_s=-1"}, "output.snapshot_interval_s.min", "must be >= 0"},
      {R, {"output.snapshot_interval_s=20"}, "output.snapshot_interval_s.max", "must be <= 12"},
      {R, {"output.tracked_parcels=20000"}, "output.tracked_parcels.max", "must be <= 10000"},
      {R,
       {"models.auto_tolerance=1.5"},
       "models.auto_tolerance.range",
       "models.auto_tolerance = 1.5: must be in (0, 1)"},
  };
}

// A bad case that adds its own probes starts from none: the examples carry ten, and the messages
// name the added probes' indices from 0.
void ClearProbesForEdit(const BadCase& bc, Case& c) {
  if (bc.edit && bc.rule_id.rfind("probes.", 0) == 0) c.clear_probes();
}

TEST(CaseValidation, EachRuleRejectsItsBadCaseWithItsMessage) {
  for (const auto& bc : BadCases()) {
    Case c = LoadExample(bc.base);
    for (const auto& o : bc.overrides) {
      const auto errs = ApplyOverride(c, o);
      ASSERT_TRUE(errs.empty()) << o << ": " << errs[0].ToString();
    }
    ClearProbesForEdit(bc, c);
    if (bc.edit) bc.edit(c);
    const auto v = Validate(c);
    bool found = false;
    std::string all;
    for (const auto& x : v) {
      all += "\n  [" + x.rule_id + "] " + x.ToString();
      if (x.rule_id == bc.rule_id) {
        found = true;
        EXPECT_NE(x.ToString().find(bc.message), std::string::npos)
            << bc.rule_id << ": message was: " << x.ToString()
            << "\n expected to contain: " << bc.message;
      }
    }
    EXPECT_TRUE(found) << bc.rule_id << " did not fire for " << bc.base << "; got:" << all;
  }
}

TEST(CaseValidation, EveryRuleTheValidatorChecksHasABadCase) {
  // Collect the ids of all rules evaluated on the valid examples and on the bad cases, then demand
  // that each one appears as the rule of some bad case above.
  std::set<std::string> evaluated;
  for (const auto& name : kExamples) Validate(LoadExample(name), &evaluated);
  std::set<std::string> covered;
  for (const auto& bc : BadCases()) {
    Case c = LoadExample(bc.base);
    for (const auto& o : bc.overrides) ApplyOverride(c, o);
    ClearProbesForEdit(bc, c);
    if (bc.edit) bc.edit(c);
    Validate(c, &evaluated);
    covered.insert(bc.rule_id);
  }
  for (const auto& id : evaluated) {
    EXPECT_TRUE(covered.count(id)) << "rule " << id << " has no bad case in this test";
  }
  EXPECT_GE(evaluated.size(), 90u);
}

// Windows that fit: flush with a wall, the whole width, a disc touching both walls; averaging
// INSTANTANEOUS needs no step per sample.
TEST(CaseValidation, ProbeWindowsInsideTheRiserAreValid) {
  Case c = LoadExample("riser_table1");
  AddWindow(c, "flush_left", 0.0035, 0.5, 0.007, 0.01, 0);
  AddWindow(c, "flush_right", 0.08 - 0.0035, 0.5, 0.007, 0.01, 0);
  AddWindow(c, "whole_width", 0.04, 0.5, 0.08, 0, 0);
  AddWindow(c, "disc", 0.04, 0.96, 0, 0, 0.04);
  AddWindow(c, "height_only", 0.001, 0.2, 0, 0.05, 0);  // width dx = 2 mm: [0, 0.002] m
  const auto v = Validate(c);
  EXPECT_TRUE(v.empty()) << v[0].ToString();

  ASSERT_TRUE(ApplyOverride(c, "time.sample_rate_hz=10000").empty());
  for (int k = 0; k < c.probes_size(); ++k) {
    c.mutable_probes(k)->set_averaging(riser::v1::INSTANTANEOUS);
  }
  const auto w = Validate(c);
  EXPECT_TRUE(w.empty()) << w[0].ToString();
  // With SAMPLE_INTERVAL each probe is refused on its own path.
  c.mutable_probes(2)->set_averaging(riser::v1::SAMPLE_INTERVAL);
  const auto x = Validate(c);
  ASSERT_EQ(x.size(), 1u);
  EXPECT_EQ(x[0].path, "probes[2].averaging");
  EXPECT_EQ(x[0].value, "SAMPLE_INTERVAL");
}

// A fixed step longer than the sample interval is time.sample_rate_hz.step, not also one error per
// probe.
TEST(CaseValidation, FixedStepAboveTheIntervalIsOneError) {
  Case c = LoadExample("riser_table1");
  ASSERT_TRUE(ApplyOverride(c, "time.fixed_dt_s=1e-4").empty());
  ASSERT_TRUE(ApplyOverride(c, "time.sample_rate_hz=20000").empty());
  const auto v = Validate(c);
  ASSERT_EQ(v.size(), 1u) << v[0].ToString();
  EXPECT_EQ(v[0].rule_id, "time.sample_rate_hz.step");
}

// models.unguarded_stability_study: the step-limit rules become warnings (same rule id and
// message), every other rule still refuses, and the switch reaches the solver's parameters.
TEST(CaseValidation, StabilityStudyTurnsStepLimitRulesIntoWarnings) {
  struct StepCase {
    std::string base;
    std::vector<std::string> overrides;
    std::string rule_id;
    std::string message;
  };
  // single_parcel: 0.1 s > 2 m / f'(w_t) = 0.0715 s (1.1351 tau_p); gas_channel: a fixed step of
  // 0.01 s at U_g = 0.05 m/s gives 1.5 x 0.05 x 0.01 / 6.25e-4 = 1.2 > 1; adaptive cfl 2 > 1.
  const std::vector<StepCase> cases = {
      {"single_parcel",
       {"models.drag_integration=EXPLICIT_EULER", "time.fixed_dt_s=0.1", "time.sample_rate_hz=10"},
       "models.drag_integration.step",
       "models.drag_integration = EXPLICIT_EULER: needs the time step 0.1 s (time.fixed_dt_s)"},
      {"gas_channel",
       {"time.fixed_dt_s=0.01"},
       "time.fixed_dt_s.cfl",
       "time.fixed_dt_s = 0.01: gives a CFL number 1.2"},
      {"gas_channel", {"time.adaptive.cfl=2"}, "time.adaptive.cfl.max", "must be <= 1"},
  };
  for (const auto& sc : cases) {
    Case c = LoadExample(sc.base);
    for (const auto& o : sc.overrides) ASSERT_TRUE(ApplyOverride(c, o).empty()) << o;
    const auto refused = Validate(c);
    ASSERT_EQ(refused.size(), 1u) << sc.rule_id;
    EXPECT_EQ(refused[0].rule_id, sc.rule_id);
    EXPECT_NE(refused[0].ToString().find(sc.message), std::string::npos) << refused[0].ToString();
    EXPECT_TRUE(IsStepLimitRule(sc.rule_id));
    EXPECT_FALSE(ToSolverParams(c).models.unguarded_stability_study);

    ASSERT_TRUE(ApplyOverride(c, "models.unguarded_stability_study=true").empty());
    std::vector<Violation> warnings;
    const auto errors = Validate(c, nullptr, &warnings);
    EXPECT_TRUE(errors.empty()) << sc.rule_id << ": " << errors[0].ToString();
    ASSERT_EQ(warnings.size(), 1u) << sc.rule_id;
    EXPECT_EQ(warnings[0].rule_id, sc.rule_id);
    EXPECT_EQ(warnings[0].ToString(), refused[0].ToString());
    EXPECT_TRUE(Validate(c).empty());  // without a warnings list they are dropped, not errors
    EXPECT_TRUE(ToSolverParams(c).models.unguarded_stability_study);

    // Any other rule still refuses the study case, and its step warning is still reported.
    ASSERT_TRUE(ApplyOverride(c, "grid.nx=0").empty());
    warnings.clear();
    const auto still = Validate(c, nullptr, &warnings);
    ASSERT_FALSE(still.empty()) << sc.rule_id;
    bool nx = false;
    for (const auto& v : still) {
      EXPECT_FALSE(IsStepLimitRule(v.rule_id)) << v.ToString();
      nx |= v.rule_id == "grid.nx.min";
    }
    EXPECT_TRUE(nx);
  }
  // Explicitly false is the default: the guard refuses.
  Case c = LoadExample("single_parcel");
  for (const auto& o : {"models.drag_integration=EXPLICIT_EULER", "time.fixed_dt_s=0.1",
                        "time.sample_rate_hz=10", "models.unguarded_stability_study=false"}) {
    ASSERT_TRUE(ApplyOverride(c, o).empty()) << o;
  }
  const auto v = Validate(c);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].rule_id, "models.drag_integration.step");
}

}  // namespace
}  // namespace riser::casespec
