#include "casespec/validate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <utility>

#include "casespec/derived.h"
#include "casespec/translate.h"

namespace riser::casespec {

using riser::v1::Case;
namespace sv = riser::solver;

std::string Violation::ToString() const {
  std::string s = path + " = " + value + ": " + rule;
  if (!why.empty()) s += " (" + why + ")";
  return s;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

bool NameOk(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char ch : s) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '.' || ch == '-';
    if (!ok) return false;
  }
  return true;
}

class Checker {
 public:
  Checker(std::vector<Violation>* out, std::set<std::string>* evaluated)
      : out_(out), evaluated_(evaluated) {}

  // Records rule `id` as evaluated; adds a violation when !ok. Returns ok.
  bool Require(bool ok, const std::string& id, const std::string& path, const std::string& value,
               const std::string& rule, const std::string& why) {
    if (evaluated_) evaluated_->insert(id);
    if (!ok) out_->push_back({id, path, value, rule, why});
    return ok;
  }

  // Lower and upper bounds as two rules, "<path>.min" and "<path>.max". NaN fails the lower bound.
  bool Range(const std::string& path, double v, double lo, bool lo_open, double hi,
             const std::string& why) {
    const bool lo_ok = lo_open ? v > lo : v >= lo;
    const std::string lo_rule = std::string("must be ") + (lo_open ? "> " : ">= ") + Num(lo);
    if (!Require(lo_ok, path + ".min", path, Num(v), lo_rule, why)) {
      if (evaluated_ && hi < kInf) evaluated_->insert(path + ".max");
      return false;
    }
    if (hi < kInf)
      return Require(v <= hi, path + ".max", path, Num(v), "must be <= " + Num(hi), why);
    return true;
  }

 private:
  std::vector<Violation>* out_;
  std::set<std::string>* evaluated_;
};

}  // namespace

bool IsStepLimitRule(const std::string& rule_id) {
  return rule_id == "models.drag_integration.step" || rule_id == "time.fixed_dt_s.cfl" ||
         rule_id == "time.adaptive.cfl.max";
}

std::vector<Violation> Validate(const Case& c, std::set<std::string>* evaluated,
                                std::vector<Violation>* warnings) {
  std::vector<Violation> out;
  Checker ck(&out, evaluated);
  // A stability study (docs/stability.md) runs past the step limits on purpose; the solver's
  // divergence checks stop what goes wrong.
  const bool study = c.models().unguarded_stability_study();

  ck.Require(NameOk(c.name()), "name.format", "name", "\"" + c.name() + "\"",
             "must be 1-64 characters of [A-Za-z0-9_.-]",
             "the name labels results, files and database rows");
  if (!ck.Require(c.scene() != riser::v1::SCENE_UNSPECIFIED && riser::v1::Scene_IsValid(c.scene()),
                  "scene.set", "scene", riser::v1::Scene_Name(c.scene()),
                  "must be RISER, PERIODIC_BOX, SINGLE_PARCEL or GAS_CHANNEL",
                  "the scene decides which sub-models run")) {
    return out;  // every other rule depends on the scene
  }
  const auto scene = c.scene();
  const bool riser = scene == riser::v1::RISER;
  const bool box = scene == riser::v1::PERIODIC_BOX;
  const bool single = scene == riser::v1::SINGLE_PARCEL;
  const bool channel = scene == riser::v1::GAS_CHANNEL;
  const bool collides = riser || box;
  const sv::CaseParams p = ToSolverParams(c);
  const bool gas_used = riser || channel || single || p.models.gas_solve;

  // Geometry.
  bool geom_ok = ck.Range("geometry.width_m", c.geometry().width_m(), 0, true, 10,
                          "the riser width is a positive length; 10 m bounds industrial risers");
  geom_ok &= ck.Range("geometry.height_m", c.geometry().height_m(), 0, true, 100,
                      "the riser height is a positive length; 100 m bounds industrial risers");
  bool depth_ok = true;
  if (collides) {
    if (c.geometry().depth_model() == riser::v1::MONOLAYER) {
      depth_ok =
          ck.Require(c.geometry().depth_m() == 0, "geometry.depth_m.unused", "geometry.depth_m",
                     Num(c.geometry().depth_m()), "must be 0 (unset) with depth_model MONOLAYER",
                     "the monolayer reading takes the depth from the particle diameter");
    } else {
      depth_ok = ck.Range("geometry.depth_m", c.geometry().depth_m(), 0, true, 10,
                          "the slab depth turns parcel counts into 3D volume fractions");
    }
  }

  // Grid.
  bool grid_ok = ck.Range("grid.nx", c.grid().nx(), 1, false, 4096,
                          "at least one cell; 4096 bounds memory and run time");
  grid_ok &= ck.Range("grid.ny", c.grid().ny(), 1, false, 16384,
                      "at least one cell; 16384 bounds memory and run time");
  if (grid_ok) {
    const double cells = static_cast<double>(c.grid().nx()) * c.grid().ny();
    grid_ok = ck.Require(cells <= 4e6, "grid.cells", "grid.nx x grid.ny", Num(cells),
                         "must be <= 4e6 cells", "the 2D pressure solve must fit memory and time");
  }

  // Particles.
  const bool has_particles = riser || box || single;
  bool part_ok = true;
  if (has_particles) {
    part_ok &= ck.Range("particles.diameter_m", c.particles().diameter_m(), 0, true, 0.01,
                        "a particle has a positive size; above 10 mm is not a CFB solid");
    part_ok &= ck.Range("particles.density_kg_m3", c.particles().density_kg_m3(), 0, true, 25000,
                        "solids are denser than 0 and lighter than 25000 kg/m3");
    if (collides) {
      ck.Range("particles.restitution", c.particles().restitution(), 0, false, 1,
               "a restitution coefficient lies in [0, 1]");
      ck.Range("particles.tangential_restitution", c.particles().tangential_restitution(), -1,
               false, 1, "beta0 of the three-parameter model lies in [-1, 1] (-1: smooth)");
      ck.Range("particles.friction", c.particles().friction(), 0, false, 2,
               "a Coulomb friction coefficient is >= 0; above 2 is not a real surface");
    }
    if (riser || single) {
      ck.Range("particles.wall_restitution", c.particles().wall_restitution(), 0, false, 1,
               "a restitution coefficient lies in [0, 1]");
      ck.Range("particles.wall_tangential_restitution", c.particles().wall_tangential_restitution(),
               0, false, 1, "a restitution coefficient lies in [0, 1]");
    }
    part_ok &=
        ck.Range("particles.max_packing", c.particles().max_packing(), 0, false, 0.7405,
                 "0 selects 0.63; no packing of equal spheres exceeds pi/(3 sqrt 2) = 0.7405");
  }

  // Gas.
  bool gas_ok = true;
  if (gas_used) {
    gas_ok &= ck.Range("gas.density_kg_m3", c.gas().density_kg_m3(), 0, true, 1000,
                       "a gas has a positive density; 1000 kg/m3 is a liquid");
    gas_ok &= ck.Range("gas.viscosity_pa_s", c.gas().viscosity_pa_s(), 0, true, 1,
                       "viscosity is positive; gases are below 1 Pa s");
    ck.Range("gas.temperature_k", c.gas().temperature_k(), 0, true, 5000,
             "an absolute temperature is positive");
    ck.Range("gas.les_cv", c.gas().les_cv(), 0, false, 1,
             "0 selects the documented default; C_v of Eq. (11) is a small positive constant");
    ck.Range("gas.gravity_m_s2", c.gas().gravity_m_s2(), 0, false, 100, "0 selects 9.81 m/s2");
    if (riser || channel) {
      gas_ok &= ck.Range("gas.superficial_velocity_m_s", c.gas().superficial_velocity_m_s(), 0,
                         true, 100, "the gas must flow up through the inlet; 100 m/s is past CFB");
      ck.Range("gas.outlet_pressure_pa", c.gas().outlet_pressure_pa(), 0, true, 1e8,
               "an absolute pressure is positive");
    }
    if (single) {
      ck.Require(c.gas().superficial_velocity_m_s() == 0, "gas.superficial_velocity_m_s.still",
                 "gas.superficial_velocity_m_s", Num(c.gas().superficial_velocity_m_s()),
                 "must be 0 in SINGLE_PARCEL", "the single parcel settles in still gas");
    }
    if (has_particles && part_ok && gas_ok) {
      const double ratio = c.particles().density_kg_m3() / c.gas().density_kg_m3();
      ck.Require(ratio >= 100, "particles.density_kg_m3.ratio", "particles.density_kg_m3",
                 Num(c.particles().density_kg_m3()),
                 "must be >= 100 x gas.density_kg_m3 (" + Num(100 * c.gas().density_kg_m3()) + ")",
                 "Eq. (12) drops added mass, Basset and lift forces because rho_s >> rho_g");
    }
    if (channel && gas_ok && geom_ok) {
      const double re = c.gas().density_kg_m3() * c.gas().superficial_velocity_m_s() *
                        c.geometry().width_m() / c.gas().viscosity_pa_s();
      ck.Require(re < 1000, "gas.superficial_velocity_m_s.laminar", "gas.superficial_velocity_m_s",
                 Num(c.gas().superficial_velocity_m_s()),
                 "must give a channel Reynolds number rho U W / mu < 1000 (here " + Num(re) + ")",
                 "GAS_CHANNEL checks the solver against laminar plane Poiseuille flow");
    }
  }

  // Sub-cells fit the grid.
  if (collides) {
    bool sub_ok = ck.Range("grid.subcells_x", c.grid().subcells_x(), 1, false, 64,
                           "at least one collision sub-cell per cell");
    sub_ok &= ck.Range("grid.subcells_y", c.grid().subcells_y(), 1, false, 64,
                       "at least one collision sub-cell per cell");
    if (sub_ok && grid_ok && geom_ok && part_ok) {
      const double d = c.particles().diameter_m();
      const double sx = c.geometry().width_m() / c.grid().nx() / c.grid().subcells_x();
      const double sy = c.geometry().height_m() / c.grid().ny() / c.grid().subcells_y();
      ck.Require(
          sx >= d, "grid.subcells_x.fit", "grid.subcells_x", Num(c.grid().subcells_x()),
          "sub-cell width dx/subcells_x = " + Num(sx) + " m must be >= the diameter " + Num(d),
          "a sub-cell narrower than a particle cannot hold a collision pair");
      ck.Require(
          sy >= d, "grid.subcells_y.fit", "grid.subcells_y", Num(c.grid().subcells_y()),
          "sub-cell height dy/subcells_y = " + Num(sy) + " m must be >= the diameter " + Num(d),
          "a sub-cell narrower than a particle cannot hold a collision pair");
    }
  }

  // Parcels.
  bool parcels_ok = true;
  if (collides) {
    parcels_ok &= ck.Range("parcels.real_per_parcel", c.parcels().real_per_parcel(), 1, false, 1e15,
                           "a parcel stands for at least one real particle");
  }
  if (riser) {
    parcels_ok &= ck.Range("parcels.inflow_rate", c.parcels().inflow_rate(), 0, true, 1e12,
                           "solids must enter the riser");
    parcels_ok &= ck.Range("parcels.inlet_velocity_m_s", c.parcels().inlet_velocity_m_s(), 0, true,
                           100, "parcels enter upward through the bottom");
    if (parcels_ok) {
      ck.Require(p.inflow_parcels_per_s <= 1e8, "parcels.inflow_rate.parcels",
                 "parcels.inflow_rate", Num(c.parcels().inflow_rate()),
                 "must give <= 1e8 parcels/s (here " + Num(p.inflow_parcels_per_s) + ")",
                 "each parcel costs memory and time; raise real_per_parcel instead");
    }
  }

  // Models: switches that need another, and scene compatibility.
  if (p.models.les) {
    ck.Require(p.models.gas_solve, "models.les.needs_gas", "models.les", "true",
               "needs models.gas_solve = true", "the subgrid viscosity acts in the gas solve");
  }
  if (p.models.two_way_coupling) {
    ck.Require(p.models.gas_solve, "models.two_way_coupling.needs_gas", "models.two_way_coupling",
               "true", "needs models.gas_solve = true",
               "the drag reaction of Eq. (10) acts in the gas solve");
  }
  if (channel || single) {
    ck.Require(p.models.collisions == sv::CollisionScheme::kNone, "models.collisions.scene",
               "models.collisions", riser::v1::CollisionScheme_Name(c.models().collisions()),
               std::string("must be COLLISIONS_NONE or unset in ") + riser::v1::Scene_Name(scene),
               channel ? "the gas channel has no parcels" : "one parcel has no collision partner");
  }
  if (channel) {
    ck.Require(!p.models.two_way_coupling, "models.two_way_coupling.scene",
               "models.two_way_coupling", "true", "must be false or unset in GAS_CHANNEL",
               "the gas channel has no parcels");
  }
  if (c.models().has_auto_tolerance()) {
    const double tol = c.models().auto_tolerance();
    ck.Require(tol > 0 && tol < 1, "models.auto_tolerance.range", "models.auto_tolerance", Num(tol),
               "must be in (0, 1)",
               "the tolerance is the largest estimated relative effect on the result that a "
               "sub-model models.auto drops may have: 0 would keep everything, 1 drop everything");
  }
  if (!channel) {
    ck.Require(p.models.gas_solve || !riser, "models.gas_solve.riser", "models.gas_solve", "false",
               "must be true or unset in RISER", "the riser's gas is driven by the solve");
  }

  // Time.
  const auto& t = c.time();
  bool time_ok =
      ck.Range("time.end_s", t.end_s(), 0, true, 1e5, "the run must advance; 1e5 s bounds");
  bool dt_ok = ck.Require(t.step_case() != riser::v1::Time::STEP_NOT_SET, "time.step.set",
                          "time.step", "unset", "must set time.fixed_dt_s or time.adaptive",
                          "the solver needs a time step rule");
  if (t.has_adaptive()) {
    const auto& a = t.adaptive();
    const bool cfl_ok = ck.Range("time.adaptive.cfl", a.cfl(), 0, true, 1,
                                 "the explicit advection is stable for a Courant number <= 1");
    // Above 1 is a step-limit warning in a stability study; the step rule itself is still sound.
    dt_ok &= cfl_ok || (study && a.cfl() > 1 && std::isfinite(a.cfl()));
    dt_ok &= ck.Range("time.adaptive.dt_min_s", a.dt_min_s(), 0, true, 1, "a positive step");
    dt_ok &= ck.Range("time.adaptive.dt_max_s", a.dt_max_s(), 0, true, 1, "a positive step");
    if (dt_ok) {
      dt_ok = ck.Require(a.dt_max_s() >= a.dt_min_s(), "time.adaptive.dt_order",
                         "time.adaptive.dt_max_s", Num(a.dt_max_s()),
                         "must be >= time.adaptive.dt_min_s (" + Num(a.dt_min_s()) + ")",
                         "the bounds enclose the adaptive step");
    }
  } else if (t.step_case() == riser::v1::Time::kFixedDtS) {
    dt_ok &= ck.Range("time.fixed_dt_s", t.fixed_dt_s(), 0, true, 1, "a positive step");
  }
  ck.Range("time.sample_rate_hz", t.sample_rate_hz(), 0, true, 1e6,
           "signals are sampled at a positive rate");
  if (time_ok) {
    ck.Require(t.averaging_start_s() >= 0 && t.averaging_start_s() < t.end_s(),
               "time.averaging_start_s.before_end", "time.averaging_start_s",
               Num(t.averaging_start_s()), "must be in [0, time.end_s = " + Num(t.end_s()) + ")",
               "averaging must start before the run ends");
  }
  if (dt_ok && t.sample_rate_hz() > 0) {
    const double dt_small = t.has_adaptive() ? t.adaptive().dt_min_s() : t.fixed_dt_s();
    ck.Require(1.0 / t.sample_rate_hz() >= dt_small, "time.sample_rate_hz.step",
               "time.sample_rate_hz", Num(t.sample_rate_hz()),
               "the sampling interval 1/rate must be >= the smallest step " + Num(dt_small) + " s",
               "a signal cannot be sampled more often than the solution advances");
  }

  // Periodic box initial state.
  bool box_ok = true;
  if (box) {
    box_ok = ck.Range("box.eps_s", c.box().eps_s(), 0, true, kInf, "the box must hold solids");
    if (box_ok && part_ok) {
      box_ok =
          ck.Require(c.box().eps_s() < p.eps_s_max, "box.eps_s.packing", "box.eps_s",
                     Num(c.box().eps_s()), "must be below the packing limit " + Num(p.eps_s_max),
                     "g0 of Eq. (3) diverges at packing");
    }
    box_ok &= ck.Range("box.granular_temperature_m2_s2", c.box().granular_temperature_m2_s2(), 0,
                       true, 1e4, "the particles must move for collisions to happen");
  }

  // Derived cross-checks: need valid inputs.
  const bool inputs_ok = geom_ok && grid_ok && part_ok && gas_ok && depth_ok && parcels_ok && dt_ok;
  if (inputs_ok) {
    const Derived d = Derive(p);
    if (!single && t.has_fixed_dt_s()) {
      ck.Require(d.cfl <= 1.0, "time.fixed_dt_s.cfl", "time.fixed_dt_s", Num(t.fixed_dt_s()),
                 "gives a CFL number " + Num(d.cfl) + " = " + Num(d.cfl_velocity_m_s) +
                     " m/s x dt / min(dx, dy); must be <= 1",
                 "explicit advection of gas and parcels is unstable above one cell per step");
    }
    const bool drag_acts = riser || single || (box && p.models.gas_solve);
    if (drag_acts && p.models.drag_integration == sv::DragIntegration::kExplicitEuler) {
      ck.Require(d.dt_s <= d.explicit_euler_dt_limit_s, "models.drag_integration.step",
                 "models.drag_integration", "EXPLICIT_EULER",
                 "needs the time step " + Num(d.dt_s) + " s (" +
                     (t.has_fixed_dt_s() ? "time.fixed_dt_s" : "time.adaptive.dt_max_s") +
                     ") <= 2 m / f'(w_t) = " + Num(d.explicit_euler_dt_limit_s) + " s",
                 "forward Euler multiplies the slip error by 1 - dt f'(w)/m and diverges beyond; "
                 "denser cells and larger slips lower the limit further; use EXPONENTIAL");
    }
    if (riser) {
      ck.Require(d.transport_velocity_m_s > 0, "gas.superficial_velocity_m_s.transport",
                 "gas.superficial_velocity_m_s", Num(c.gas().superficial_velocity_m_s()),
                 "must exceed the terminal velocity " + Num(d.terminal_velocity_m_s) + " m/s",
                 "below it the gas cannot carry the solids up and the riser fills");
      ck.Require(d.inlet_eps_s < p.eps_s_max, "parcels.inlet_packing", "parcels.inflow_rate",
                 Num(c.parcels().inflow_rate()),
                 "gives an inlet solids fraction " + Num(d.inlet_eps_s) +
                     ", which must be below the packing limit " + Num(p.eps_s_max),
                 "Gs / (rho_s v_in) above packing cannot enter; lower the rate or the weight, "
                 "or raise the inlet velocity or the depth");
      ck.Require(
          d.parcels_in_domain <= 5e7, "parcels.capacity", "parcels.inflow_rate",
          Num(c.parcels().inflow_rate()),
          "gives about " + Num(d.parcels_in_domain) + " parcels in the riser; must be <= 5e7",
          "5e7 parcels fill several GB; raise real_per_parcel");
    }
    if (box && box_ok) {
      ck.Require(d.parcels_in_domain >= 2 && d.parcels_in_domain <= 5e7, "box.parcels", "box.eps_s",
                 Num(c.box().eps_s()),
                 "gives " + Num(d.parcels_in_domain) + " parcels; must be in [2, 5e7]",
                 "collisions need two parcels; memory bounds the count; change real_per_parcel");
    }
  }

  if (single && geom_ok) {
    const auto& r = c.release();
    ck.Require(r.x_m() > 0 && r.x_m() < c.geometry().width_m(), "release.x_m.inside", "release.x_m",
               Num(r.x_m()), "must be inside (0, " + Num(c.geometry().width_m()) + ")",
               "the parcel starts inside the domain");
    ck.Require(r.y_m() > 0 && r.y_m() < c.geometry().height_m(), "release.y_m.inside",
               "release.y_m", Num(r.y_m()),
               "must be inside (0, " + Num(c.geometry().height_m()) + ")",
               "the parcel starts inside the domain");
    ck.Require(std::abs(r.u_m_s()) <= 100, "release.u_m_s.max", "release.u_m_s", Num(r.u_m_s()),
               "|u| must be <= 100 m/s", "a start velocity beyond 100 m/s is not a CFB particle");
    ck.Require(std::abs(r.v_m_s()) <= 100, "release.v_m_s.max", "release.v_m_s", Num(r.v_m_s()),
               "|v| must be <= 100 m/s", "a start velocity beyond 100 m/s is not a CFB particle");
  }

  // Probes.
  std::set<std::string> names;
  for (int k = 0; k < c.probes_size(); ++k) {
    const auto& pr = c.probes(k);
    const std::string base = "probes[" + std::to_string(k) + "]";
    ck.Require(NameOk(pr.name()), "probes.name.format", base + ".name", "\"" + pr.name() + "\"",
               "must be 1-64 characters of [A-Za-z0-9_.-]", "probe names label result datasets");
    ck.Require(names.insert(pr.name()).second, "probes.name.unique", base + ".name",
               "\"" + pr.name() + "\"", "must be unique among the probes",
               "results are stored under the probe's name");
    // The window: sizes >= 0, a disc or a rectangle, no larger than the riser.
    bool size_ok = true;
    for (const auto& [field, v] : {std::pair<const char*, double>{"width_m", pr.width_m()},
                                   {"height_m", pr.height_m()},
                                   {"radius_m", pr.radius_m()}}) {
      size_ok &= ck.Require(v >= 0, std::string("probes.") + field + ".min", base + "." + field,
                            Num(v), "must be >= 0", "0 leaves the window's size to the grid cell");
    }
    const bool disc = pr.radius_m() > 0;
    const bool rectangle = pr.width_m() > 0 || pr.height_m() > 0;
    if (size_ok) {
      size_ok = ck.Require(!(disc && rectangle), "probes.window.shape", base + ".radius_m",
                           Num(pr.radius_m()), "must be 0 when width_m or height_m is set",
                           "a window is a disc or a rectangle, not both");
    }
    if (size_ok && geom_ok) {
      const double w = c.geometry().width_m(), h = c.geometry().height_m();
      size_ok &=
          ck.Require(pr.width_m() <= w, "probes.width_m.max", base + ".width_m", Num(pr.width_m()),
                     "must be <= geometry.width_m = " + Num(w), "a window wider than the riser");
      size_ok &= ck.Require(pr.height_m() <= h, "probes.height_m.max", base + ".height_m",
                            Num(pr.height_m()), "must be <= geometry.height_m = " + Num(h),
                            "a window taller than the riser");
      const bool narrow = w <= h;
      size_ok &=
          ck.Require(2 * pr.radius_m() <= std::min(w, h), "probes.radius_m.max", base + ".radius_m",
                     Num(pr.radius_m()),
                     std::string("2 radius_m must be <= geometry.") +
                         (narrow ? "width_m = " : "height_m = ") + Num(std::min(w, h)),
                     std::string("a window ") + (narrow ? "wider" : "taller") + " than the riser");
    }
    if (!disc && !rectangle) {
      if (geom_ok) {
        ck.Require(pr.x_m() > 0 && pr.x_m() < c.geometry().width_m(), "probes.x_m.inside",
                   base + ".x_m", Num(pr.x_m()),
                   "must be inside the domain (0, " + Num(c.geometry().width_m()) + ")",
                   "a probe samples the cell that contains it");
        ck.Require(pr.y_m() > 0 && pr.y_m() < c.geometry().height_m(), "probes.y_m.inside",
                   base + ".y_m", Num(pr.y_m()),
                   "must be inside the domain (0, " + Num(c.geometry().height_m()) + ")",
                   "a probe samples the cell that contains it");
      }
    } else if (size_ok && geom_ok && grid_ok) {
      // The window's extent as the solver takes it (an unset side of a rectangle is the cell's).
      const sv::Probe& sp = p.probes[k];
      const double half_x = disc ? sp.radius_m : 0.5 * sp.width_m;
      const double half_y = disc ? sp.radius_m : 0.5 * sp.height_m;
      const auto inside = [&](const char* field, double centre, double half, double extent) {
        const double lo = centre - half, hi = centre + half;
        const double tol = 1e-9 * extent;  // a window flush with a wall, up to rounding
        ck.Require(lo >= -tol && hi <= extent + tol, std::string("probes.") + field + ".window",
                   base + "." + field, Num(centre),
                   "the window [" + Num(lo) + ", " + Num(hi) +
                       "] m must lie inside the riser [0, " + Num(extent) + "] m",
                   "move the probe or narrow the window");
      };
      inside("x_m", pr.x_m(), half_x, c.geometry().width_m());
      inside("y_m", pr.y_m(), half_y, c.geometry().height_m());
    }
  }
  // The box-car of SAMPLE_INTERVAL, the default probes' averaging too, averages whole steps: at
  // least one per sample interval. A fixed step longer than the interval (or an adaptive dt_min_s)
  // is time.sample_rate_hz.step already.
  const double rate = t.sample_rate_hz();
  const double dt_small = t.has_adaptive() ? t.adaptive().dt_min_s() : t.fixed_dt_s();
  if (dt_ok && rate > 0 && rate <= 1e6 && 1.0 / rate >= dt_small) {
    const double interval = 1.0 / rate;
    const double dt_large = t.has_adaptive() ? t.adaptive().dt_max_s() : t.fixed_dt_s();
    const std::string rule = "needs the sample interval 1/time.sample_rate_hz = " + Num(interval) +
                             " s >= the step " + Num(dt_large) + " s (" +
                             (t.has_adaptive() ? "time.adaptive.dt_max_s" : "time.fixed_dt_s") +
                             ")";
    const std::string why =
        "an averaging time shorter than the step: a box-car needs at least one step per sample; "
        "sample less often, lower the step or use INSTANTANEOUS";
    for (int k = 0; k < c.probes_size(); ++k) {
      const auto averaging = c.probes(k).averaging();
      if (averaging == riser::v1::INSTANTANEOUS) continue;
      ck.Require(
          interval >= dt_large, "probes.averaging.step",
          "probes[" + std::to_string(k) + "].averaging",
          averaging == riser::v1::SAMPLE_INTERVAL ? "SAMPLE_INTERVAL" : "unset (SAMPLE_INTERVAL)",
          rule, why);
    }
    if (c.probes_size() == 0 && riser) {
      ck.Require(interval >= dt_large, "probes.averaging.step", "probes",
                 "unset (default probes, SAMPLE_INTERVAL)", rule, why);
    }
  }

  // Output.
  if (time_ok) {
    ck.Range("output.snapshot_interval_s", c.output().snapshot_interval_s(), 0, false, t.end_s(),
             "0 disables snapshots; an interval past time.end_s would write none");
  }
  ck.Require(c.output().tracked_parcels() <= 10000, "output.tracked_parcels.max",
             "output.tracked_parcels", Num(c.output().tracked_parcels()), "must be <= 10000",
             "each track is a dataset; 10000 bounds the result file");

  if (study) {
    std::vector<Violation> errors;
    for (auto& v : out) {
      if (!IsStepLimitRule(v.rule_id)) {
        errors.push_back(std::move(v));
      } else if (warnings) {
        warnings->push_back(std::move(v));
      }
    }
    out = std::move(errors);
  }
  return out;
}

}  // namespace riser::casespec
