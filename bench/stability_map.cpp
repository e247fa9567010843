// stability_map: where each time integration of riser fails as dt or eps_s grows, written as CSV
// files for tools/plot_stability.py (docs/stability.md):
//   drag.csv  explicit Euler against the exponential integrator of Eq. (12), dt / tau from 0.1 to
//             100: linear drag (analytic solution) and the Table 1 particle settling with the
//             Di Felice law through the single_parcel driver (reference: dt = tau_p / 1000);
//   dsmc.csv  the periodic box at one fixed dt, eps_s from 0.01 to 0.6, Nanbu and NTC, sub-cycling
//             on and off: collision count against kinetic theory and Eq. (33), Haff cooling;
//   gas.csv   the gas channel at U_g = 1 m/s with a fixed dt, Courant number 0.1 to 3, with the
//             solver's step check on (as in a run) and off (the scheme itself), and the verdict
//             of the case validator.
// Usage: stability_map --out DIR [--quick]   (--quick: fewer points, for a smoke run)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "solver/drag_difelice.h"
#include "solver/errors.h"
#include "solver/fields.h"
#include "solver/gas_solver.h"
#include "solver/parcel_motion.h"
#include "solver/radial_distribution.h"
#include "solver/riser_simulation.h"
#include "solver/scene_box.h"
#include "solver/scene_single_parcel.h"
#include "tests/dsmc_test_box.h"
#include "tests/settling_case.h"

namespace {

namespace sv = riser::solver;
namespace ts = riser::solver::testing;

// dt / tau ladder, ten points per decade from 0.1 to 100, plus the analytic Euler boundary 2.
std::vector<double> DragLadder(bool quick) {
  std::vector<double> h;
  const int per_decade = quick ? 3 : 10;
  for (int k = 0; k <= 3 * per_decade; ++k)
    h.push_back(0.1 * std::pow(10.0, double(k) / per_decade));
  h.push_back(2.0);
  std::sort(h.begin(), h.end());
  return h;
}

// Classifies a slip sequence w_0 .. w_n (n >= 20) by the amplitude A1 = max |w| over the last ten
// steps against A0 over the ten before: "diverged" when it grows (or is not finite, or the
// parcel left the column), "decays" when it shrinks, else "neutral" (a bounded oscillation or
// limit cycle, h = 2 for linear drag); "-oscillating" when the sign alternates at the end.
std::string Classify(const std::vector<double>& w, bool left_domain) {
  const std::size_t n = w.size();
  if (left_domain || n < 21) return "diverged";
  double a0 = 0, a1 = 0;
  for (std::size_t k = n - 20; k < n - 10; ++k) a0 = std::max(a0, std::abs(w[k]));
  for (std::size_t k = n - 10; k < n; ++k) a1 = std::max(a1, std::abs(w[k]));
  const bool alternating = w[n - 1] * w[n - 2] < 0 && w[n - 2] * w[n - 3] < 0;
  std::string s;
  if (!std::isfinite(a1) || a1 > a0 * (1 + 1e-6)) {
    s = "diverged";
  } else if (a1 < 1e-12 * std::abs(w[0]) || a1 < 0.999 * a0) {
    s = "decays";
  } else {
    s = "neutral";
  }
  if (alternating && s != "diverged") s += "-oscillating";
  return s;
}

// (a) Linear drag: dv/dt = (u_g - v) / tau + a, with the slip from v_inf = u_g + a tau decaying
// as w(t) = w0 e^(-t / tau) (dw/dt = -w / tau). Explicit Euler multiplies w by 1 - h per step
// (h = dt / tau; |1 - h| > 1 for h > 2), the exponential step by e^-h (exact).
void DragLinear(std::ofstream& out, bool quick) {
  constexpr double tau = 0.063, ug = 2.0, a = -9.81 * (1.0 - 1.2 / 1700.0);
  const double v_inf = ug + a * tau;
  for (const auto scheme :
       {sv::DragIntegration::kExplicitEuler, sv::DragIntegration::kExponential}) {
    for (double h : DragLadder(quick)) {
      // Error at t = 10 tau (or after one step when dt > 10 tau); growth over 50 steps.
      const int n_t = std::max(1, static_cast<int>(std::lround(10.0 / h)));
      const int n_run = std::max(n_t, 50);
      double v = 0, y = 0, err_t = 0, max_err = 0;
      std::vector<double> w = {v - v_inf};
      for (int n = 1; n <= n_run; ++n) {
        const auto s = sv::Translate(0, y, 0, v, 0, ug, 0, a, 1.0 / tau, 1.0, h * tau, scheme);
        v = s.v;
        y = s.y;
        w.push_back(v - v_inf);
        const double exact = v_inf + w[0] * std::exp(-h * n);
        const double e = std::abs(v - exact) / std::abs(w[0]);
        if (n == n_t) err_t = e;
        max_err = std::max(max_err, std::isfinite(e) ? e : INFINITY);
        if (!std::isfinite(v) || std::abs(w.back()) > 1e30) break;
      }
      const double amp = scheme == sv::DragIntegration::kExplicitEuler ? 1.0 - h : std::exp(-h);
      out << "linear," << (scheme == sv::DragIntegration::kExplicitEuler ? "euler" : "exponential")
          << "," << h << "," << n_t * h << "," << err_t << "," << max_err << ","
          << std::abs(w.back() / w.front()) << "," << amp << "," << Classify(w, false) << "\n";
    }
  }
}

// 1000 m column: the longest runs (12 tau_p of reference, hundreds of steps of 100 tau_p) never
// reach the bottom.
sv::CaseParams Settling(double dt, double end_s, sv::DragIntegration scheme) {
  return ts::SettlingCase(dt, end_s, scheme, 1000.0);
}

// (a') The Table 1 particle settling from rest with the Di Felice law (Eq. 13-16) through the
// single_parcel driver: velocity error at t = 10 tau_p against a run at dt = tau_p / 1000, and
// the slip from w_t after 50 steps. The linearised Euler limit there is 2 m / f'(w_t) =
// 1.1351 tau_p (docs/parcels.md).
void DragSettling(std::ofstream& out, bool quick) {
  const double tau = sv::StokesRelaxationTime(1700, 1e-4, 1.5e-5);
  const double wt = sv::TerminalVelocity(1700, 1.2, 1e-4, 1.5e-5, 9.81);
  const double dt_ref = tau / 1000.0;
  const auto ref =
      sv::RunSingleParcel(Settling(dt_ref, 12.0 * tau, sv::DragIntegration::kExponential));
  auto v_ref = [&](double t) {
    const auto k = static_cast<std::size_t>(std::lround(t / dt_ref));
    return k < ref.size() ? ref[k].v : -wt;  // beyond 12 tau_p the reference sits at -w_t
  };
  for (const auto scheme :
       {sv::DragIntegration::kExplicitEuler, sv::DragIntegration::kExponential}) {
    for (double h : DragLadder(quick)) {
      const int n_t = std::max(1, static_cast<int>(std::lround(10.0 / h)));
      const int n_run = std::max(n_t, 50);
      const auto track =
          sv::RunSingleParcel(Settling(h * tau, n_run * h * tau * (1 + 1e-12), scheme));
      const bool left = track.size() < static_cast<std::size_t>(n_run + 1);
      std::vector<double> w = {wt};  // slip from -w_t at rest
      double max_err = 0, err_t = NAN;
      for (std::size_t n = 1; n < track.size(); ++n) {
        w.push_back(track[n].v + wt);
        const double e = std::abs(track[n].v - v_ref(track[n].t_s)) / wt;
        max_err = std::max(max_err, e);
        if (static_cast<int>(n) == n_t) err_t = e;
      }
      if (left) max_err = INFINITY;
      const double growth = std::abs(w.back()) / wt;
      out << "difelice,"
          << (scheme == sv::DragIntegration::kExplicitEuler ? "euler" : "exponential") << "," << h
          << "," << n_t * h << "," << (left && std::isnan(err_t) ? INFINITY : err_t) << ","
          << max_err << "," << growth << ","
          << (scheme == sv::DragIntegration::kExplicitEuler ? 1.0 - h / 1.1351 : 0.0) << ","
          << Classify(w, left) << "\n";
    }
  }
}

// (b) DSMC in the periodic box at one dt: 4 x 4 cells of half a mean free path (the box is 2 l,
// below the size at which dense inelastic boxes cluster), 400 parcels per cell, one sub-cell,
// e = 0.9, smooth; theta0 = 1 m^2/s^2. Run to t = tau_Haff (at least 10 steps). Per step the
// expected parcel collisions are those of kinetic theory for the measured theta and each cell's
// count (ExpectedStepCollisions), with and without the single-step clipping of Nanbu.
void DsmcMap(std::ofstream& out, bool quick) {
  constexpr double dt = 1e-5;  // [s]: nu dt = 0.014 at eps_s = 0.01, 40 at eps_s = 0.6
  constexpr double e = 0.9;
  std::vector<double> eps_list = {0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.55, 0.6};
  if (quick) eps_list = {0.01, 0.2, 0.5};
  for (const auto scheme : {sv::CollisionScheme::kModifiedNanbu, sv::CollisionScheme::kNtc}) {
    for (bool sub : {true, false}) {
      for (double eps : eps_list) {
        const double g0 = sv::RadialDistributionG0(eps, 0.63);
        const sv::CaseParams p = ts::BoxCase(eps, 4, 4, 0.5 * ts::MeanFreePath(eps, g0),
                                             quick ? 100 : 400, 1, scheme, true, e);
        sv::DsmcSettings set;
        set.subcycling = sub;
        sv::BoxCooling box(p, set);
        const double m = static_cast<double>(box.parcels().size());
        const double nu0 = ts::CollisionFrequency(
            ts::ExpectedPartnerDensityG0(p, box.parcels().size()), ts::kTheta0);
        const double tau = ts::HaffTau(e, nu0);
        const int steps = std::clamp(static_cast<int>(std::ceil(tau / dt)), 10, 3000);
        double kinetic = 0, clipped = 0, eq33 = 0;
        for (int s = 0; s < steps; ++s) {
          const double theta = sv::GranularTemperature(box.parcels());
          box.Step(dt);
          kinetic += ts::ExpectedStepCollisions(box.dsmc(), p, theta, dt, false, e);
          clipped += ts::ExpectedStepCollisions(box.dsmc(), p, theta, dt, true);
          eq33 += m * 6.77 * eps / p.d_p * g0 * std::sqrt(theta) * dt;  // Eq. (33), mean eps_s
        }
        const auto& t = box.dsmc().totals();
        const double measured = static_cast<double>(t.parcel_collisions);
        const double theta = sv::GranularTemperature(box.parcels());
        const double time = box.time_s();
        // Cooling time from theta(t) = theta0 / (1 + t / tau)^2: tau = t / (sqrt(theta0/theta) -
        // 1).
        const double tau_meas = time / (std::sqrt(ts::kTheta0 / theta) - 1.0);
        out << (scheme == sv::CollisionScheme::kNtc ? "ntc" : "nanbu") << "," << (sub ? 1 : 0)
            << "," << eps << "," << g0 << "," << nu0 * dt << "," << steps << "," << m << ","
            << t.max_guard_probability << "," << t.subcycled_cell_steps << ","
            << t.unguarded_cell_steps << "," << t.g0_clamped_cell_steps << "," << measured / kinetic
            << "," << measured / clipped << "," << clipped / kinetic << "," << measured / eq33
            << "," << theta / ts::HaffTheta(time, tau) << "," << tau_meas / tau << "\n";
        std::fprintf(stderr, "dsmc %s sub=%d eps=%.2f nu dt=%.3g: measured/kinetic %.4f\n",
                     scheme == sv::CollisionScheme::kNtc ? "ntc" : "nanbu", sub ? 1 : 0, eps,
                     nu0 * dt, measured / kinetic);
      }
    }
  }
}

// (c) The gas channel (cases/gas_channel.textproto, W = 10 mm, H = 0.2 m, 16 x 128) at
// U_g = 1 m/s (Re = 800; convection-dominated: the viscous number is 0.04 at Courant 1), started
// from rest, with a fixed dt = c dy / (1.5 U_g) (c the Courant number of the Poiseuille peak),
// 400 steps (two flow-through times at c = 1).
void GasMap(std::ofstream& out, bool quick) {
  std::vector<double> cfl = {0.1,  0.2, 0.3, 0.5, 0.7, 0.8,  0.9, 0.95, 1.0,
                             1.05, 1.1, 1.2, 1.3, 1.5, 1.75, 2.0, 2.5,  3.0};
  if (quick) cfl = {0.5, 1.5, 3.0};
  const std::string path = std::string(RISER_SOURCE_DIR) + "/cases/gas_channel.textproto";
  for (double c : cfl) {
    for (bool guard : {true, false}) {
      auto r = riser::casespec::ReadCaseWithOverrides(path, {"gas.superficial_velocity_m_s=1"});
      if (!r.ok()) throw std::runtime_error(r.errors[0].ToString());
      const double dy = r.value.geometry().height_m() / r.value.grid().ny();
      const double dt = c * dy / 1.5;
      r.value.mutable_time()->set_fixed_dt_s(dt);
      std::string verdict = "accepted";
      double validator_cfl = 0;
      for (const auto& v : riser::casespec::Validate(r.value)) {
        if (v.rule_id == "time.fixed_dt_s.cfl") verdict = v.rule_id;
      }
      {
        const double dx = r.value.geometry().width_m() / r.value.grid().nx();
        validator_cfl = 1.5 * 1.0 * dt / std::min(dx, dy);
      }
      const sv::CaseParams p = riser::casespec::ToSolverParams(r.value);
      sv::GasSolverOptions opt;
      opt.enforce_step_limits = guard;
      sv::GasFields f(sv::GridOfCase(p));
      sv::GasSolver gas(p, f, opt);
      std::string status = "bounded", reason;
      int steps = 0;
      double max_cfl = 0, max_v = 0;
      try {
        for (; steps < 400; ++steps) {
          gas.Step(dt, steps, steps * dt);
          max_cfl = std::max(max_cfl, gas.last_stats().cfl);
          for (double x : f.v) max_v = std::max(max_v, std::abs(x));
          for (double x : f.u) max_v = std::max(max_v, std::abs(x));
        }
      } catch (const sv::DivergenceError& e) {
        reason = e.what();
        status = reason.find("CFL number") != std::string::npos ||
                         reason.find("viscous CFL") != std::string::npos
                     ? "refused"
                     : "diverged";
      }
      std::replace(reason.begin(), reason.end(), ',', ';');
      std::replace(reason.begin(), reason.end(), '"', '\'');
      out << c << "," << dt << "," << (guard ? 1 : 0) << "," << verdict << "," << validator_cfl
          << "," << steps << "," << max_cfl << "," << max_v / p.superficial_velocity << ","
          << status << ",\"" << reason << "\"\n";
      std::fprintf(stderr, "gas cfl=%.2f guard=%d: %s after %d steps %s\n", c, guard ? 1 : 0,
                   status.c_str(), steps, reason.c_str());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--quick") {
      quick = true;
    } else {
      std::fprintf(stderr, "usage: stability_map --out DIR [--quick]\n");
      return 2;
    }
  }
  if (out_dir.empty()) {
    std::fprintf(stderr, "usage: stability_map --out DIR [--quick]\n");
    return 2;
  }
  std::filesystem::create_directories(out_dir);
  try {
    {
      std::ofstream drag(out_dir + "/drag.csv");
      drag.precision(10);
      drag << "law,scheme,dt_over_tau,t_over_tau,error_at_t,max_error,final_slip_ratio,"
              "amplification,status\n";
      DragLinear(drag, quick);
      DragSettling(drag, quick);
    }
    {
      std::ofstream gas(out_dir + "/gas.csv");
      gas.precision(10);
      gas << "cfl,dt_s,step_check,validator,validator_cfl,steps,max_solver_cfl,max_speed_over_ug,"
             "status,reason\n";
      GasMap(gas, quick);
    }
    {
      std::ofstream dsmc(out_dir + "/dsmc.csv");
      dsmc.precision(10);
      dsmc << "scheme,subcycling,eps_s,g0,nu_dt,steps,parcels,max_guard_probability,"
              "subcycled_cell_steps,unguarded_cell_steps,g0_clamped_cell_steps,"
              "measured_over_kinetic,measured_over_single_step,single_step_over_kinetic,"
              "measured_over_eq33,theta_over_haff,cooling_time_over_haff\n";
      DsmcMap(dsmc, quick);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stability_map: %s\n", e.what());
    return 3;
  }
  std::printf("wrote %s/drag.csv, dsmc.csv, gas.csv\n", out_dir.c_str());
  return 0;
}
