#include "casespec/submodels.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "solver/porosity.h"
#include "solver/radial_distribution.h"
#include "solver/sgs_yoshizawa.h"

namespace riser::casespec {

namespace sv = riser::solver;

namespace {

// g0 of Eq. (3) with the DSMC driver's clamp (g0 <= 100, docs/dsmc.md), so a state at or above
// packing gives a finite, large number rather than infinity.
double G0Clamped(double eps_s, double eps_s_max) {
  if (!(eps_s > 0) || !(eps_s_max > 0)) return 1.0;
  const double clamp = eps_s_max * std::pow(1.0 - 1.0 / 100.0, 3);
  return sv::RadialDistributionG0(std::min(eps_s, clamp), eps_s_max);
}

// Saturating share x / (1 + x) of a process with rate ratio x against a competing one.
double Share(double x) { return x > 0 ? x / (1.0 + x) : 0.0; }

// Mass loading phi = eps_s rho_s / ((1 - eps_s) rho_g): solids mass per gas mass in a volume.
double MassLoading(double eps_s, double rho_s, double rho_g) {
  if (!(rho_g > 0) || !(eps_s > 0) || eps_s >= 1) return 0.0;
  return eps_s * rho_s / ((1.0 - eps_s) * rho_g);
}

}  // namespace

bool ExplicitModels::Has(SubModel m) const {
  switch (m) {
    case SubModel::kCollisions:
      return collisions;
    case SubModel::kRadialDistribution:
      return radial_distribution;
    case SubModel::kRotation:
      return rotation;
    case SubModel::kLes:
      return les;
    case SubModel::kTwoWayCoupling:
      return two_way_coupling;
  }
  return false;
}

bool IsOn(const sv::ModelSwitches& s, SubModel m) {
  switch (m) {
    case SubModel::kCollisions:
      return s.collisions != sv::CollisionScheme::kNone;
    case SubModel::kRadialDistribution:
      return s.radial_distribution;
    case SubModel::kRotation:
      return s.rotation;
    case SubModel::kLes:
      return s.les;
    case SubModel::kTwoWayCoupling:
      return s.two_way_coupling;
  }
  return false;
}

SubModelReport AssessSubModels(const sv::CaseParams& p, const Derived& d) {
  SubModelReport r;
  const bool riser = p.scene == sv::Scene::kRiser;
  const bool box = p.scene == sv::Scene::kPeriodicBox;
  const bool channel = p.scene == sv::Scene::kGasChannel;
  const bool collides = riser || box;
  const bool gas = p.models.gas_solve && (riser || channel || box);

  r.quantity = riser     ? "the time-mean eps_s profile"
               : box     ? "the cooling rate (granular temperature against time)"
               : channel ? "the gas velocity profile"
                         : "the parcel track";

  // The time collisions compete in. Where drag acts, a particle forgets its velocity in the drag
  // relaxation time tau_p = w_t / g' (Derive: Dallavalle drag at the terminal slip), so what a
  // collision does to it lasts about tau_p; over the whole run the run's length bounds it. The
  // box without gas has no drag: its collisions act for the whole run (end_s).
  const bool drag_acts = riser || (box && p.models.gas_solve);
  if (drag_acts && d.tau_p_drag_s > 0) {
    r.reference_time_s = std::min(d.tau_p_drag_s, p.end_time_s > 0 ? p.end_time_s : d.tau_p_drag_s);
    r.reference_time_name = "drag relaxation time tau_p";
  } else {
    r.reference_time_s = p.end_time_s;
    r.reference_time_name = "simulated time end_s (no drag)";
  }

  // The two states. The riser's eps_s spans the dilute estimate Gs / (rho_s (U_g - w_t)) of the
  // transport zone and the entering stream Gs / (rho_s v_in) at the dense bottom; the profile holds
  // both, so the verdict takes the larger effect. The box has one state.
  if (riser) {
    r.eps_dilute = d.mean_eps_s;
    r.eps_dense = std::max(d.inlet_eps_s, d.mean_eps_s);
  } else if (box) {
    r.eps_dilute = r.eps_dense = p.box_eps_s;
  }
  r.g0_dilute = G0Clamped(r.eps_dilute, p.eps_s_max);
  r.g0_dense = G0Clamped(r.eps_dense, p.eps_s_max);
  r.nu_dilute_hz = CollisionFrequency(r.eps_dilute, r.g0_dilute, p.d_p, d.relative_velocity_m_s);
  r.nu_dense_hz = CollisionFrequency(r.eps_dense, r.g0_dense, p.d_p, d.relative_velocity_m_s);
  r.collision_probability_dilute = r.nu_dilute_hz * d.dt_s;
  r.collision_probability_dense = r.nu_dense_hz * d.dt_s;
  r.stokes_number = riser ? d.stokes_number : 0.0;
  const double delta = sv::LesFilterWidth(d.dx_m, d.dy_m);
  if (delta > 0 && d.tau_p_drag_s > 0) {
    r.filter_stokes_number = d.tau_p_drag_s * p.superficial_velocity / delta;
  }
  r.mass_loading_dense = MassLoading(r.eps_dense, p.rho_s, p.rho_g);

  if (collides) {
    // Collisions. N_c = nu_c T_ref is the number of collisions a particle has while its velocity
    // is its own (T_ref = tau_p with drag). Drag pulls each particle's velocity towards the local
    // gas at rate 1/tau_p, collisions redistribute it among the particles at rate nu_c; in the
    // balance of the velocity fluctuations (granular temperature, lateral dispersion towards the
    // walls) the two rates add, so the share collisions control is nu_c / (nu_c + 1/tau_p) =
    // N_c / (1 + N_c). That is the estimated relative effect of dropping them: ~N_c when N_c << 1
    // (collisions cannot redistribute momentum before drag resets it), -> 1 when N_c >> 1.
    // Without drag (box) T_ref = end_s and N_c counts the collisions of the run: Haff cooling gives
    // theta(t)/theta0 = (1 + t/tau)^-2, tau = 4 / ((1 - e^2) nu_0) (docs/dsmc.md), so the
    // relative change of theta at t = end_s is 1 - (1 + x)^-2 with x = (1 - e^2) N_c / 4, which
    // is <= N_c / (1 + N_c) for every e in [0, 1] (2x ~ (1 - e^2) N_c / 2 <= N_c for small N_c,
    // and both tend to 1): the share is a bound there. Crude: one relative speed scale (w_t in
    // the riser, from the velocity spread of Fig. 11) and the homogeneous rate of Eq. (2); the
    // clusters the run forms are denser than either state.
    SubModelEstimate c;
    c.model = SubModel::kCollisions;
    c.name = "collisions";
    c.number_symbol = "N_c = nu_c T_ref";
    c.number_dilute = r.nu_dilute_hz * r.reference_time_s;
    c.number_dense = r.nu_dense_hz * r.reference_time_s;
    c.effect_dilute = Share(c.number_dilute);
    c.effect_dense = Share(c.number_dense);
    c.effect = std::max(c.effect_dilute, c.effect_dense);
    r.estimates.push_back(c);

    // g0. By Eq. (2)-(3) the collision rate is proportional to g0, so dropping g0 (g0 = 1) lowers
    // the rate by the factor 1/g0: a relative change 1 - 1/g0 of the collision rate with respect
    // to the full model (g0 - 1 with respect to the g0 = 1 rate, the printed number). The result
    // changes by that fraction of the part collisions control: (1 - 1/g0) N_c / (1 + N_c). In
    // the box the Haff cooling rate dtheta/dt at t = 0 is proportional to nu, so there the
    // estimate is the exact relative change of the initial cooling rate times the share (~1).
    SubModelEstimate g;
    g.model = SubModel::kRadialDistribution;
    g.name = "g0";
    g.number_symbol = "g0(eps_s) - 1";
    g.number_dilute = r.g0_dilute - 1.0;
    g.number_dense = r.g0_dense - 1.0;
    g.effect_dilute = (1.0 - 1.0 / r.g0_dilute) * c.effect_dilute;
    g.effect_dense = (1.0 - 1.0 / r.g0_dense) * c.effect_dense;
    g.effect = std::max(g.effect_dilute, g.effect_dense);
    r.estimates.push_back(g);

    // Rotation. Spin enters only through the contact velocity of the collision impulse (Eq. 22;
    // the wall laws of Eq. 30-31 do not spin the parcel, and the rotational drag of Eq. 17 only
    // damps spin), so without collisions rotation does nothing. In Walton's model the tangential
    // impulse obeys |J_t| <= mu_f |J_n| in both branches (sliding: equality; sticking: by its
    // condition), and dropping rotation changes only the spin part of g_t, hence at most that
    // impulse: the effect is bounded by min(1, mu_f) times the collision effect. Crude: a bound,
    // likely above the true effect since the spin contribution is a fraction of g_t.
    SubModelEstimate rot;
    rot.model = SubModel::kRotation;
    rot.name = "rotation";
    rot.number_symbol = "mu_f";
    rot.number_dilute = rot.number_dense = p.mu_f;
    const double mu = std::clamp(p.mu_f, 0.0, 1.0);
    rot.effect_dilute = mu * c.effect_dilute;
    rot.effect_dense = mu * c.effect_dense;
    rot.effect = std::max(rot.effect_dilute, rot.effect_dense);
    r.estimates.push_back(rot);
  }

  if (gas) {
    // LES. Eq. (11) with Yoshizawa's closure is a Smagorinsky model, nu_t = C_v^1.5 C_eps^-0.5
    // Delta^2 |S| (sgs_yoshizawa.h). With the strain rate of the mean flow |S| ~ U_g / W the
    // ratio r = nu_t / nu says how much of the viscous stress at the filter scale the model
    // carries; dropping it changes that stress by r / (1 + r). That changes the mean gas profile
    // across the riser (the wall shear layers), and the particles follow a change on the scale W
    // with the first-order response 1 / (1 + St_W), St_W = tau_p U_g / W. So the effect on the
    // eps_s profile is r / (1 + r) / (1 + St_W); in the gas channel the gas is the result
    // (weight 1). Crude: |S| from the mean flow underestimates the near-wall shear.
    // Measured (docs/speed_accuracy.md, the 4 s ladder of riser_demo, LES off against the case as
    // written): 0.10 with a noise floor of 0.046. This estimate gives 0.117 there. The first
    // version weighted with the filter-scale response 1 / (1 + St_Delta), St_Delta = 57, and gave
    // 0.0072, below the measured effect: the subgrid viscosity acts on the particles through the
    // mean profile, not through eddies of size Delta.
    SubModelEstimate les;
    les.model = SubModel::kLes;
    les.name = "LES";
    les.number_symbol = "nu_t / nu, |S| ~ U_g/W";
    const double nu = p.rho_g > 0 ? p.mu_g / p.rho_g : 0.0;
    const double strain = p.width_m > 0 ? p.superficial_velocity / p.width_m : 0.0;
    const double c_v = p.les_cv > 0 ? p.les_cv : sv::kYoshizawaCv;
    const double nu_t = std::pow(c_v, 1.5) / std::sqrt(sv::kYoshizawaCeps) * delta * delta * strain;
    r.eddy_viscosity_ratio = nu > 0 ? nu_t / nu : 0.0;
    les.number_dilute = les.number_dense = r.eddy_viscosity_ratio;
    // St_W is the riser's Stokes number of the derived quantities (the gas acts only in the
    // riser and the gas channel).
    const double weight = channel ? 1.0 : 1.0 / (1.0 + r.stokes_number);
    les.effect = les.effect_dilute = les.effect_dense = Share(r.eddy_viscosity_ratio) * weight;
    r.estimates.push_back(les);

    if (collides) {
      // Two-way coupling. In a volume the particles exchange with the gas the momentum they carry;
      // per unit of gas momentum that is the mass loading phi = eps_s rho_s / ((1 - eps_s) rho_g)
      // (equal velocities). The drag reaction of Eq. (10) therefore holds a share phi / (1 + phi)
      // of the gas momentum budget (in the developed riser it carries the solids' weight, which the
      // gas pressure gradient then has to balance). Crude: slip and the pressure gradient's share
      // are not weighed separately.
      SubModelEstimate tw;
      tw.model = SubModel::kTwoWayCoupling;
      tw.name = "two-way coupling";
      tw.number_symbol = "phi = eps_s rho_s/(eps_g rho_g)";
      tw.number_dilute = MassLoading(r.eps_dilute, p.rho_s, p.rho_g);
      tw.number_dense = r.mass_loading_dense;
      tw.effect_dilute = Share(tw.number_dilute);
      tw.effect_dense = Share(tw.number_dense);
      tw.effect = std::max(tw.effect_dilute, tw.effect_dense);
      r.estimates.push_back(tw);
    }
  }
  return r;
}

void ApplyModelsAuto(const SubModelReport& r, const ExplicitModels& explicit_set, double tolerance,
                     sv::ModelSwitches* models, sv::ModelsAutoRecord* record) {
  record->tolerance = tolerance;
  record->chosen.clear();
  // Estimates come in report order: collisions before g0 and rotation, which depend on it.
  for (const auto& e : r.estimates) {
    if (explicit_set.Has(e.model)) continue;
    bool on = e.needed(tolerance);
    double effect = e.effect;
    const bool through_collisions =
        e.model == SubModel::kRadialDistribution || e.model == SubModel::kRotation;
    if (through_collisions && models->collisions == sv::CollisionScheme::kNone) {
      on = false;  // acts only inside collisions, which do not run
      effect = 0.0;
    }
    switch (e.model) {
      case SubModel::kCollisions:
        models->collisions = on ? (models->collisions == sv::CollisionScheme::kNone
                                       ? sv::CollisionScheme::kModifiedNanbu
                                       : models->collisions)
                                : sv::CollisionScheme::kNone;
        break;
      case SubModel::kRadialDistribution:
        models->radial_distribution = on;
        break;
      case SubModel::kRotation:
        models->rotation = on;
        break;
      case SubModel::kLes:
        models->les = on;
        break;
      case SubModel::kTwoWayCoupling:
        models->two_way_coupling = on;
        break;
    }
    record->chosen.push_back({e.name, on, effect});
  }
}

namespace {

void Line(std::string& out, const char* label, double value, const char* unit,
          const std::string& note = "") {
  char buf[256];
  std::snprintf(buf, sizeof buf, "  %-40s %14.6g %-8s %s\n", label, value, unit, note.c_str());
  out += buf;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

std::string FormatSubModels(const sv::CaseParams& p, const SubModelReport& r,
                            const ExplicitModels& explicit_set, double tolerance) {
  const bool riser = p.scene == sv::Scene::kRiser;
  std::string out = "sub-models (estimated relative effect of dropping each on " + r.quantity +
                    "; docs/submodels.md):\n";
  if (r.estimates.empty()) {
    out += "  none of the switchable sub-models acts in this scene\n";
    return out;
  }
  const bool collides = p.scene == sv::Scene::kRiser || p.scene == sv::Scene::kPeriodicBox;
  if (collides) {
    Line(out, "reference time T_ref", r.reference_time_s, "s", r.reference_time_name);
    if (riser) {
      Line(out, "collision frequency, dilute", r.nu_dilute_hz, "1/s",
           "eps_s " + Num(r.eps_dilute) + ", g0 " + Num(r.g0_dilute));
      Line(out, "collision frequency, dense bottom", r.nu_dense_hz, "1/s",
           "eps_s " + Num(r.eps_dense) + ", g0 " + Num(r.g0_dense));
      Line(out, "collision probability / step, dilute", r.collision_probability_dilute, "-",
           "DSMC guard sub-cycles above 0.5");
      Line(out, "collision probability / step, bottom", r.collision_probability_dense, "-",
           "DSMC guard sub-cycles above 0.5");
    } else {
      Line(out, "collision frequency (with g0)", r.nu_dense_hz, "1/s",
           "eps_s " + Num(r.eps_dense) + ", g0 " + Num(r.g0_dense));
      Line(out, "collision probability / step", r.collision_probability_dense, "-",
           "DSMC guard sub-cycles above 0.5");
    }
  }
  if (riser) Line(out, "Stokes number tau_p U_g / W", r.stokes_number, "-");
  if (r.filter_stokes_number > 0 && p.models.gas_solve) {
    Line(out, "Stokes number tau_p U_g / Delta", r.filter_stokes_number, "-");
  }
  const bool case_auto = p.models_auto.tolerance > 0;
  char buf[320];
  std::snprintf(buf, sizeof buf, "  %-17s %-32s %10s %10s %9s  %-5s %s\n", "sub-model", "number",
                riser ? "dilute" : "", riser ? "bottom" : "value", "effect", "case",
                (std::string("models.auto at ") + Num(tolerance) +
                 (case_auto ? "" : " (models.auto_tolerance unset)"))
                    .c_str());
  out += buf;
  bool collisions_auto_on = true;
  for (const auto& e : r.estimates) {
    std::string pick;
    if (explicit_set.Has(e.model)) {
      pick = std::string(IsOn(p.models, e.model) ? "on" : "off") + " (set by the case)";
    } else {
      bool on = e.needed(tolerance);
      const bool through_collisions =
          e.model == SubModel::kRadialDistribution || e.model == SubModel::kRotation;
      if (through_collisions && !collisions_auto_on) on = false;
      pick = std::string(on ? "on" : "off") + (on ? " (needed)" : " (negligible)");
    }
    if (e.model == SubModel::kCollisions) {
      collisions_auto_on =
          explicit_set.Has(e.model) ? IsOn(p.models, e.model) : e.needed(tolerance);
    }
    std::snprintf(buf, sizeof buf, "  %-17s %-32s %10s %10.3g %9.3g  %-5s %s\n", e.name.c_str(),
                  e.number_symbol.c_str(), riser ? Num(e.number_dilute).c_str() : "",
                  e.number_dense, e.effect, IsOn(p.models, e.model) ? "on" : "off", pick.c_str());
    out += buf;
  }
  if (case_auto) {
    out += "  models.auto chose:";
    if (p.models_auto.chosen.empty()) out += " nothing (every switch is set by the case)";
    for (std::size_t k = 0; k < p.models_auto.chosen.size(); ++k) {
      const auto& ch = p.models_auto.chosen[k];
      out += (k ? ", " : " ") + ch.model + " " + (ch.on ? "on" : "off");
    }
    out += "\n";
  }
  return out;
}

}  // namespace riser::casespec
