#include "casespec/derived.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "solver/drag_difelice.h"
#include "solver/porosity.h"
#include "solver/radial_distribution.h"

namespace riser::casespec {

namespace sv = riser::solver;

Derived Derive(const sv::CaseParams& p) {
  Derived d;
  const bool has_grid = p.nx > 0 && p.ny > 0;
  if (has_grid) {
    d.dx_m = p.width_m / p.nx;
    d.dy_m = p.height_m / p.ny;
    d.subcell_dx_m = d.dx_m / std::max(1, p.subcells_x);
    d.subcell_dy_m = d.dy_m / std::max(1, p.subcells_y);
  }
  const bool has_particles = p.scene != sv::Scene::kGasChannel && p.d_p > 0 && p.rho_s > 0;
  if (has_particles) {
    d.particle_mass_kg = std::numbers::pi / 6.0 * p.d_p * p.d_p * p.d_p * p.rho_s;
    if (p.mu_g > 0 && p.rho_g > 0) {
      d.tau_p_stokes_s = sv::StokesRelaxationTime(p.rho_s, p.d_p, p.mu_g);
      d.terminal_velocity_m_s = sv::TerminalVelocity(p.rho_s, p.rho_g, p.d_p, p.mu_g, p.gravity);
      d.terminal_reynolds = p.rho_g * p.d_p * d.terminal_velocity_m_s / p.mu_g;
      d.tau_p_drag_s = d.terminal_velocity_m_s / (p.gravity * (1.0 - p.rho_g / p.rho_s));
      // f'(w_t) by a central difference of f(w) = K(w) w (Eq. 13-16 at eps_g = 1); f is smooth
      // in w > 0, so a relative step of 1e-5 leaves a truncation error of ~1e-10.
      const auto force = [&](double w) {
        return sv::DiFeliceDragCoefficient(p.d_p, p.rho_g, p.mu_g, 1.0, w) * w;
      };
      const double w = d.terminal_velocity_m_s;
      const double h = 1e-5 * w;
      const double slope =
          w > 0 ? (force(w + h) - force(w - h)) / (2.0 * h)
                : sv::DiFeliceDragCoefficient(p.d_p, p.rho_g, p.mu_g, 1.0, 0.0);  // f'(0) = K(0)
      if (slope > 0) d.explicit_euler_dt_limit_s = 2.0 * d.particle_mass_kg / slope;
    }
  }
  d.flow_depth_m = p.depth_model == sv::DepthModel::kSlab ? p.depth_m : p.d_p;
  d.dt_s = p.adaptive_dt ? p.dt_max_s : p.fixed_dt_s;
  if (p.mu_g > 0 && p.rho_g > 0) {
    d.gas_reynolds = p.rho_g * p.superficial_velocity * p.width_m / p.mu_g;
    if (has_grid) {
      d.viscous_number =
          p.mu_g / p.rho_g * d.dt_s * (1.0 / (d.dx_m * d.dx_m) + 1.0 / (d.dy_m * d.dy_m));
    }
  }
  if (p.temperature_k > 0)
    d.mach = p.superficial_velocity / std::sqrt(1.4 * 287.0 * p.temperature_k);

  if (p.scene == sv::Scene::kRiser && has_particles) {
    d.parcels_per_s = p.inflow_parcels_per_s;
    d.real_particles_per_s = p.inflow_parcels_per_s * p.real_per_parcel;
    d.solids_mass_flow_kg_s = d.real_particles_per_s * d.particle_mass_kg;
    if (p.width_m > 0 && d.flow_depth_m > 0) {
      d.solids_flux_kg_m2_s = d.solids_mass_flow_kg_s / (p.width_m * d.flow_depth_m);
    }
    if (p.inlet_velocity > 0 && p.width_m > 0) {
      if (p.depth_model == sv::DepthModel::kSlab) {
        d.inlet_eps_s = d.solids_flux_kg_m2_s / (p.rho_s * p.inlet_velocity);
      } else {
        // Area of particle disks crossing the inlet line per second, over (width x speed).
        const double area_fraction = d.real_particles_per_s * 0.25 * std::numbers::pi * p.d_p *
                                     p.d_p / (p.width_m * p.inlet_velocity);
        d.inlet_eps_s = sv::SolidsFraction3DFromArea(area_fraction);
      }
    }
    d.stokes_number = p.width_m > 0 ? d.tau_p_drag_s * p.superficial_velocity / p.width_m : 0;
    d.transport_velocity_m_s = p.superficial_velocity - d.terminal_velocity_m_s;
    if (d.transport_velocity_m_s > 0) {
      d.residence_time_s = p.height_m / d.transport_velocity_m_s;
      d.parcels_in_domain = d.parcels_per_s * d.residence_time_s;
      if (p.depth_model == sv::DepthModel::kSlab) {
        d.mean_eps_s = d.solids_flux_kg_m2_s / (p.rho_s * d.transport_velocity_m_s);
      } else {
        const double area_fraction = d.real_particles_per_s * 0.25 * std::numbers::pi * p.d_p *
                                     p.d_p / (p.width_m * d.transport_velocity_m_s);
        d.mean_eps_s = sv::SolidsFraction3DFromArea(area_fraction);
      }
    }
    // Relative speed of colliding particles: the terminal velocity, the scale of the particle
    // velocity fluctuations in a riser (Fig. 11: sigma ~ 0.3-1 m/s); densest expected state is
    // the entering stream.
    d.relative_velocity_m_s = d.terminal_velocity_m_s;
    d.collision_eps_s = d.inlet_eps_s;
    d.cfl_velocity_m_s = std::max(1.5 * p.superficial_velocity, p.inlet_velocity);
  } else if (p.scene == sv::Scene::kPeriodicBox && has_particles) {
    if (p.real_per_parcel > 0 && d.particle_mass_kg > 0) {
      // Parcels that fill the box at box_eps_s.
      const double n_real = p.depth_model == sv::DepthModel::kSlab
                                ? p.box_eps_s * p.width_m * p.height_m * p.depth_m /
                                      (std::numbers::pi / 6.0 * p.d_p * p.d_p * p.d_p)
                                : std::pow(p.box_eps_s / sv::kMonolayerTo3D, 2.0 / 3.0) *
                                      p.width_m * p.height_m /
                                      (0.25 * std::numbers::pi * p.d_p * p.d_p);
      d.parcels_in_domain = n_real / p.real_per_parcel;
    }
    // <|g|> = sqrt(pi theta) for an in-plane Maxwellian of component variance theta.
    d.relative_velocity_m_s = std::sqrt(std::numbers::pi * std::max(0.0, p.box_theta));
    d.collision_eps_s = p.box_eps_s;
    d.cfl_velocity_m_s = 4.0 * std::sqrt(std::max(0.0, p.box_theta));  // 4 sigma of a component
    if (has_grid && p.box_theta > 0) {
      d.stokes_number = 0;  // no gas in the box
    }
  } else if (p.scene == sv::Scene::kGasChannel) {
    d.cfl_velocity_m_s = 1.5 * p.superficial_velocity;  // Poiseuille peak
  }
  if (has_grid && d.cfl_velocity_m_s > 0) {
    d.cfl = d.cfl_velocity_m_s * d.dt_s / std::min(d.dx_m, d.dy_m);
  }
  if (d.collision_eps_s > 0 && d.collision_eps_s < p.eps_s_max) {
    d.g0 = p.models.radial_distribution ? sv::RadialDistributionG0(d.collision_eps_s, p.eps_s_max)
                                        : 1.0;
    d.collision_frequency_hz =
        CollisionFrequency(d.collision_eps_s, d.g0, p.d_p, d.relative_velocity_m_s);
    d.max_collision_probability = d.collision_frequency_hz * d.dt_s;
  }
  return d;
}

double CollisionFrequency(double eps_s, double g0, double d_p, double g_m_s) {
  if (!(eps_s > 0) || !(d_p > 0)) return 0.0;
  return sv::NumberDensity(eps_s, d_p) * std::numbers::pi * d_p * d_p * g0 * g_m_s;
}

std::vector<ProbeEstimate> EstimateProbes(const sv::CaseParams& p, const Derived& d) {
  std::vector<ProbeEstimate> out;
  if (p.scene != sv::Scene::kRiser) return out;
  const double domain_area = p.width_m * p.height_m;
  const double interval = p.sample_rate_hz > 0 ? 1.0 / p.sample_rate_hz : 0.0;
  const double sweep = std::max(0.0, d.transport_velocity_m_s) * interval;  // v T [m]
  for (const auto& pr : p.probes) {
    ProbeEstimate e;
    e.name = pr.name;
    double lateral = 0;  // the window's width across the flow [m]
    switch (pr.window) {
      case sv::ProbeWindow::kCell:
        lateral = d.dx_m;
        e.window_area_m2 = d.dx_m * d.dy_m;
        break;
      case sv::ProbeWindow::kRectangle:
        lateral = pr.width_m;
        e.window_area_m2 = pr.width_m * pr.height_m;
        break;
      case sv::ProbeWindow::kDisc:
        lateral = 2.0 * pr.radius_m;
        e.window_area_m2 = std::numbers::pi * pr.radius_m * pr.radius_m;
        break;
    }
    if (domain_area > 0) e.mean_parcels = d.parcels_in_domain * e.window_area_m2 / domain_area;
    e.effective_parcels = e.mean_parcels;
    if (pr.averaging == sv::ProbeAveraging::kSampleInterval && e.window_area_m2 > 0) {
      e.effective_parcels = e.mean_parcels * (1.0 + lateral * sweep / e.window_area_m2);
    }
    out.push_back(e);
  }
  return out;
}

namespace {

void Line(std::string& out, const char* label, double value, const char* unit,
          const char* note = "") {
  char buf[256];
  std::snprintf(buf, sizeof buf, "  %-40s %14.6g %-8s %s\n", label, value, unit, note);
  out += buf;
}

}  // namespace

std::string FormatDerived(const sv::CaseParams& p, const Derived& d) {
  std::string out = "derived quantities of case '" + p.name + "':\n";
  Line(out, "gas cell dx", d.dx_m * 1e3, "mm");
  Line(out, "gas cell dy", d.dy_m * 1e3, "mm");
  if (p.scene == sv::Scene::kRiser || p.scene == sv::Scene::kPeriodicBox) {
    Line(out, "collision sub-cell dx", d.subcell_dx_m * 1e3, "mm");
    Line(out, "collision sub-cell dy", d.subcell_dy_m * 1e3, "mm");
  }
  if (p.scene != sv::Scene::kGasChannel) {
    Line(out, "particle relaxation time (Stokes)", d.tau_p_stokes_s, "s", "rho_s d^2/(18 mu)");
    Line(out, "terminal velocity", d.terminal_velocity_m_s, "m/s", "Eq. 12-14, still gas");
    Line(out, "terminal Reynolds number", d.terminal_reynolds, "-");
    Line(out, "relaxation time at terminal velocity", d.tau_p_drag_s, "s", "w_t / g'");
    if (p.models.drag_integration == sv::DragIntegration::kExplicitEuler) {
      Line(out, "explicit Euler step limit 2 m / f'(w_t)", d.explicit_euler_dt_limit_s, "s");
    }
  }
  if (p.scene == sv::Scene::kRiser) {
    Line(out, "parcels entering", d.parcels_per_s, "1/s");
    Line(out, "real particles entering", d.real_particles_per_s, "1/s");
    Line(out, "solids mass flow", d.solids_mass_flow_kg_s, "kg/s");
    Line(out, "flow depth (slab, or d for monolayer)", d.flow_depth_m, "m");
    Line(out, "solids flux Gs", d.solids_flux_kg_m2_s, "kg/m2s");
    Line(out, "inlet solids fraction", d.inlet_eps_s, "-");
    Line(out, "Stokes number tau_p U_g / W", d.stokes_number, "-");
    Line(out, "solids transport velocity U_g - w_t", d.transport_velocity_m_s, "m/s");
    Line(out, "residence time (dilute estimate)", d.residence_time_s, "s");
    Line(out, "parcels expected in the domain", d.parcels_in_domain, "-", "dilute estimate");
    Line(out, "mean solids fraction (dilute estimate)", d.mean_eps_s, "-");
    for (const auto& e : EstimateProbes(p, d)) {
      char note[128];
      std::snprintf(note, sizeof note, "window %.3g mm2, %.3g parcels at an instant",
                    e.window_area_m2 * 1e6, e.mean_parcels);
      Line(out, ("parcels per sample, probe " + e.name).c_str(), e.effective_parcels, "-", note);
    }
  }
  if (p.scene == sv::Scene::kPeriodicBox) {
    Line(out, "parcels in the box", d.parcels_in_domain, "-");
  }
  if (p.scene == sv::Scene::kRiser || p.scene == sv::Scene::kGasChannel) {
    Line(out, "gas Reynolds number rho U W / mu", d.gas_reynolds, "-");
    Line(out, "Mach number", d.mach, "-", "incompressible below ~0.3");
  }
  Line(out, p.adaptive_dt ? "time step (dt_max)" : "time step (fixed)", d.dt_s, "s");
  if (p.scene != sv::Scene::kSingleParcel) {
    Line(out, "CFL number at that step", d.cfl, "-");
    if (p.models.gas_solve) {
      Line(out, "viscous number nu dt (1/dx2 + 1/dy2)", d.viscous_number, "-");
    }
  }
  if (p.scene == sv::Scene::kRiser || p.scene == sv::Scene::kPeriodicBox) {
    Line(out, "collision estimate at eps_s", d.collision_eps_s, "-");
    Line(out, "radial distribution g0 there", d.g0, "-", "Eq. 3");
    Line(out, "collision frequency per particle", d.collision_frequency_hz, "1/s");
    Line(out, "largest collision probability / step", d.max_collision_probability, "-",
         "sub-cycled above 0.5");
  }
  return out;
}

}  // namespace riser::casespec
