#include "casespec/translate.h"

#include <cstdio>

#include "casespec/derived.h"

namespace riser::casespec {

using riser::v1::Case;
namespace sv = riser::solver;

sv::ModelSwitches SceneDefaultModels(riser::v1::Scene scene) {
  sv::ModelSwitches m;  // riser: everything on, Nanbu, impact-angle walls, exponential drag
  switch (scene) {
    case riser::v1::PERIODIC_BOX:
      m.gas_solve = false;
      m.les = false;
      m.two_way_coupling = false;
      break;
    case riser::v1::SINGLE_PARCEL:
      m.gas_solve = false;
      m.les = false;
      m.collisions = sv::CollisionScheme::kNone;
      m.two_way_coupling = false;
      break;
    case riser::v1::GAS_CHANNEL:
      m.les = false;
      m.rotation = false;
      m.collisions = sv::CollisionScheme::kNone;
      m.radial_distribution = false;
      m.two_way_coupling = false;
      break;
    default:
      break;
  }
  return m;
}

namespace {

sv::Scene ToScene(riser::v1::Scene s) {
  switch (s) {
    case riser::v1::PERIODIC_BOX:
      return sv::Scene::kPeriodicBox;
    case riser::v1::SINGLE_PARCEL:
      return sv::Scene::kSingleParcel;
    case riser::v1::GAS_CHANNEL:
      return sv::Scene::kGasChannel;
    default:
      return sv::Scene::kRiser;
  }
}

sv::ModelSwitches ToModels(const Case& c) {
  sv::ModelSwitches m = SceneDefaultModels(c.scene());
  const auto& pm = c.models();
  if (pm.has_gas_solve()) m.gas_solve = pm.gas_solve();
  if (pm.has_les()) m.les = pm.les();
  if (pm.has_rotation()) m.rotation = pm.rotation();
  if (pm.has_radial_distribution()) m.radial_distribution = pm.radial_distribution();
  if (pm.has_two_way_coupling()) m.two_way_coupling = pm.two_way_coupling();
  switch (pm.collisions()) {
    case riser::v1::COLLISIONS_NONE:
      m.collisions = sv::CollisionScheme::kNone;
      break;
    case riser::v1::MODIFIED_NANBU:
      m.collisions = sv::CollisionScheme::kModifiedNanbu;
      break;
    case riser::v1::NTC:
      m.collisions = sv::CollisionScheme::kNtc;
      break;
    default:
      break;
  }
  if (pm.wall_restitution() == riser::v1::WALL_CONSTANT) {
    m.wall_restitution = sv::WallRestitution::kConstant;
  } else if (pm.wall_restitution() == riser::v1::IMPACT_ANGLE) {
    m.wall_restitution = sv::WallRestitution::kImpactAngle;
  }
  if (pm.drag_integration() == riser::v1::EXPLICIT_EULER) {
    m.drag_integration = sv::DragIntegration::kExplicitEuler;
  } else if (pm.drag_integration() == riser::v1::EXPONENTIAL) {
    m.drag_integration = sv::DragIntegration::kExponential;
  }
  m.unguarded_stability_study = pm.unguarded_stability_study();
  return m;
}

// The probe's window from the fields it sets: radius_m a disc; width_m and/or height_m a
// rectangle, the unset one the cell size; none the cell. Needs the grid fields of p.
sv::Probe ToProbe(const riser::v1::Probe& pr, const sv::CaseParams& p) {
  sv::Probe out;
  out.name = pr.name();
  out.x_m = pr.x_m();
  out.y_m = pr.y_m();
  if (pr.radius_m() > 0) {
    out.window = sv::ProbeWindow::kDisc;
    out.radius_m = pr.radius_m();
  } else if (pr.width_m() > 0 || pr.height_m() > 0) {
    out.window = sv::ProbeWindow::kRectangle;
    const double dx = p.nx > 0 ? p.width_m / p.nx : 0.0;
    const double dy = p.ny > 0 ? p.height_m / p.ny : 0.0;
    out.width_m = pr.width_m() > 0 ? pr.width_m() : dx;
    out.height_m = pr.height_m() > 0 ? pr.height_m() : dy;
  }
  out.averaging = pr.averaging() == riser::v1::INSTANTANEOUS ? sv::ProbeAveraging::kInstantaneous
                                                             : sv::ProbeAveraging::kSampleInterval;
  return out;
}

}  // namespace

ExplicitModels ExplicitSwitches(const Case& c) {
  const auto& pm = c.models();
  ExplicitModels e;
  e.collisions = pm.collisions() != riser::v1::COLLISION_SCHEME_UNSPECIFIED;
  e.radial_distribution = pm.has_radial_distribution();
  e.rotation = pm.has_rotation();
  e.les = pm.has_les();
  e.two_way_coupling = pm.has_two_way_coupling();
  return e;
}

sv::CaseParams ToSolverParams(const Case& c) {
  sv::CaseParams p;
  p.name = c.name();
  p.scene = ToScene(c.scene());
  p.seed = c.seed();

  p.width_m = c.geometry().width_m();
  p.height_m = c.geometry().height_m();
  p.depth_model = c.geometry().depth_model() == riser::v1::MONOLAYER ? sv::DepthModel::kMonolayer
                                                                     : sv::DepthModel::kSlab;
  p.d_p = c.particles().diameter_m();
  p.depth_m = p.depth_model == sv::DepthModel::kSlab ? c.geometry().depth_m() : p.d_p;
  p.nx = c.grid().nx();
  p.ny = c.grid().ny();
  p.subcells_x = c.grid().subcells_x();
  p.subcells_y = c.grid().subcells_y();

  p.rho_g = c.gas().density_kg_m3();
  p.mu_g = c.gas().viscosity_pa_s();
  p.superficial_velocity = c.gas().superficial_velocity_m_s();
  p.outlet_pressure_pa = c.gas().outlet_pressure_pa();
  p.temperature_k = c.gas().temperature_k();
  p.les_cv = c.gas().les_cv() > 0 ? c.gas().les_cv() : kDefaultLesCv;
  p.gravity = c.gas().gravity_m_s2() > 0 ? c.gas().gravity_m_s2() : 9.81;

  p.rho_s = c.particles().density_kg_m3();
  p.e_pp = c.particles().restitution();
  p.e_pw = c.particles().wall_restitution();
  p.e_pw_t = c.particles().wall_tangential_restitution();
  p.beta0 = c.particles().tangential_restitution();
  p.mu_f = c.particles().friction();
  p.eps_s_max = c.particles().max_packing() > 0 ? c.particles().max_packing() : 0.63;

  p.real_per_parcel = c.parcels().real_per_parcel();
  p.inflow_parcels_per_s = c.parcels().inflow_counts() == riser::v1::REAL_PARTICLES_PER_S
                               ? c.parcels().inflow_rate() / c.parcels().real_per_parcel()
                               : c.parcels().inflow_rate();
  p.inlet_velocity = c.parcels().inlet_velocity_m_s();

  p.end_time_s = c.time().end_s();
  p.adaptive_dt = c.time().has_adaptive();
  p.fixed_dt_s = c.time().fixed_dt_s();
  if (p.adaptive_dt) {
    p.cfl = c.time().adaptive().cfl();
    p.dt_min_s = c.time().adaptive().dt_min_s();
    p.dt_max_s = c.time().adaptive().dt_max_s();
  } else {
    p.dt_min_s = p.dt_max_s = p.fixed_dt_s;
  }
  p.sample_rate_hz = c.time().sample_rate_hz();
  p.averaging_start_s = c.time().averaging_start_s();

  for (const auto& pr : c.probes()) p.probes.push_back(ToProbe(pr, p));
  if (p.probes.empty() && p.scene == sv::Scene::kRiser && p.nx > 0) {
    // Default probes: five heights, each at the centre and in the first cell off the left wall;
    // each measures its cell, averaged over the sample interval.
    const double dx = p.width_m / p.nx;
    for (int pct : {10, 30, 50, 70, 90}) {
      sv::Probe pr;
      pr.y_m = p.height_m * pct / 100.0;
      char name[32];
      std::snprintf(name, sizeof name, "centre_y%02d", pct);
      pr.name = name;
      pr.x_m = 0.5 * p.width_m;
      p.probes.push_back(pr);
      std::snprintf(name, sizeof name, "wall_y%02d", pct);
      pr.name = name;
      pr.x_m = 0.5 * dx;
      p.probes.push_back(pr);
    }
  }

  p.snapshot_interval_s = c.output().snapshot_interval_s();
  p.tracked_parcels = static_cast<int>(c.output().tracked_parcels());

  p.box_eps_s = c.box().eps_s();
  p.box_theta = c.box().granular_temperature_m2_s2();
  p.release_x_m = c.release().x_m();
  p.release_y_m = c.release().y_m();
  p.release_u = c.release().u_m_s();
  p.release_v = c.release().v_m_s();

  p.models = ToModels(c);
  if (c.models().has_auto_tolerance()) {
    const double tol = c.models().auto_tolerance();
    if (tol > 0 && tol < 1) {
      // The estimates read only the case's quantities and gas_solve, which auto never changes, so
      // assessing the scene-default model is the same as assessing the full model.
      const SubModelReport r = AssessSubModels(p, Derive(p));
      ApplyModelsAuto(r, ExplicitSwitches(c), tol, &p.models, &p.models_auto);
    }
  }
  return p;
}

}  // namespace riser::casespec
