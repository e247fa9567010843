// Quantities a user needs to judge a case before running it, derived from the case alone
// (printed by `riser validate`). Order-of-magnitude estimates where stated: they assume the dilute,
// fully developed flow, not the clusters the run will find.
#pragma once

#include <string>
#include <vector>

#include "solver/case_params.h"

namespace riser::casespec {

struct Derived {
  double dx_m = 0, dy_m = 0;  // gas cell size
  double subcell_dx_m = 0, subcell_dy_m = 0;
  double particle_mass_kg = 0;  // (pi/6) d^3 rho_s
  double parcels_per_s = 0;     // parcels entering per second
  double real_particles_per_s = 0;
  double solids_mass_flow_kg_s = 0;  // through the whole inlet
  double flow_depth_m = 0;           // slab depth, or d for the monolayer reading
  double solids_flux_kg_m2_s = 0;    // Gs = mass flow / (width x depth)
  double inlet_eps_s = 0;            // solids fraction of the entering stream
  double tau_p_stokes_s = 0;         // rho_s d^2 / (18 mu)
  double terminal_velocity_m_s = 0;  // Eq. (12)-(14), still gas, closed form
  double terminal_reynolds = 0;      // rho_g d w_t / mu
  double tau_p_drag_s = 0;           // w_t / g': relaxation time with Dallavalle drag at w_t
  // Explicit Euler limit of Eq. (12) at the terminal slip, 2 m / f'(w_t) with f(w) = K(w) w at
  // eps_g = 1 (the error of the linearised step is multiplied by 1 - dt f'(w_t) / m) [s].
  double explicit_euler_dt_limit_s = 0;
  double stokes_number = 0;           // tau_p_drag U_g / width (riser), or / (dx / sqrt(theta)) box
  double transport_velocity_m_s = 0;  // U_g - w_t: solids rise speed in dilute flow (<= 0: none)
  double residence_time_s = 0;        // height / transport velocity
  double parcels_in_domain = 0;       // parcels_per_s x residence time (riser), or box fill
  double mean_eps_s = 0;              // Gs / (rho_s transport velocity): dilute estimate
  double gas_reynolds = 0;            // rho_g U_g width / mu
  double mach = 0;                    // U_g / sqrt(1.4 R T), R = 287 J/(kg K)
  double dt_s = 0;                    // fixed dt, or dt_max when adaptive
  double cfl = 0;                     // U_ref dt / min(dx, dy), U_ref below
  double cfl_velocity_m_s = 0;        // U_ref: 1.5 U_g (channel peak), or the parcel speed scale
  double viscous_number = 0;          // nu dt (1/dx^2 + 1/dy^2); explicit diffusion needs <= 1/2
  double relative_velocity_m_s = 0;   // collision relative speed scale used below
  double collision_eps_s = 0;         // solids fraction the estimate below is made at
  double g0 = 1;                      // Eq. (3) at collision_eps_s
  double collision_frequency_hz = 0;  // n pi d^2 g0 |g| per particle
  double max_collision_probability = 0;  // that times dt: the largest P_i per step, Eq. (1)-(2)
};

Derived Derive(const solver::CaseParams& p);

// Collision frequency per particle, Eq. (2) summed over partners: nu = n pi d^2 g0 |g| with
// n = 6 eps_s / (pi d^3) and |g| the relative speed scale (w_t in the riser, sqrt(pi theta) in the
// box). 0 for eps_s <= 0 or d_p <= 0.
double CollisionFrequency(double eps_s, double g0, double d_p, double g_m_s);

// Parcels a probe sample rests on, in the dilute riser estimate (RISER scene only).
//   mean_parcels = parcels_in_domain x window_area / (width x height): parcels in the window at an
//     instant (the window's area: the cell dx dy, the rectangle, or pi r^2);
//   effective_parcels = SAMPLE_INTERVAL: the parcels the box-car over T = 1/sample_rate_hz sees,
//     those in the window plus those crossing it at v = max(transport velocity, 0) during T, i.e.
//     the parcels in the area the window sweeps, window_area + window width x v T:
//     mean_parcels (1 + width v T / window_area) (= (h + v T) / h for a rectangle or cell of
//     height h; a disc's mean chord is pi r / 2); INSTANTANEOUS: mean_parcels.
// Counting noise dominates a sample resting on few parcels: its relative spread is about
// 1/sqrt(effective_parcels).
struct ProbeEstimate {
  std::string name;
  double window_area_m2 = 0;
  double mean_parcels = 0;
  double effective_parcels = 0;
};

// Below this many effective parcels per sample a probe measures counting noise (`riser validate`
// warns).
inline constexpr double kMinProbeParcels = 10;

// One estimate per probe of p (in order) for a RISER case; empty for the other scenes.
std::vector<ProbeEstimate> EstimateProbes(const solver::CaseParams& p, const Derived& d);

// Human-readable table of the derived quantities, one per line with units.
std::string FormatDerived(const solver::CaseParams& p, const Derived& d);

}  // namespace riser::casespec
