#include "solver/scene_single_parcel.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "solver/drag_difelice.h"
#include "solver/errors.h"
#include "solver/fields.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"

namespace riser::solver {

double SingleParcelTimeStep(const CaseParams& c) {
  if (!c.adaptive_dt && c.fixed_dt_s > 0) return c.fixed_dt_s;
  if (c.dt_max_s > 0) return c.dt_max_s;
  return StokesRelaxationTime(c.rho_s, c.d_p, c.mu_g) / 20.0;
}

std::vector<TrackPoint> RunSingleParcel(const CaseParams& c, double release_omega) {
  Grid g;
  g.nx = std::max(c.nx, 1);
  g.ny = std::max(c.ny, 1);
  g.width_m = c.width_m;
  g.height_m = c.height_m;
  GasFields f(g);
  // Still gas in hydrostatic balance, Eq. (7) with u_g = 0: dp/dy = -rho_g g.
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      f.p[g.cell(i, j)] = c.outlet_pressure_pa + c.rho_g * c.gravity * (c.height_m - g.yc(j));
    }
  }
  ParcelPushConfig cfg = ParcelPushConfig::FromCase(c);
  cfg.boundary = ParcelBoundary::kRiser;
  cfg.inflow_parcels_per_s = 0;
  cfg.two_way_coupling = false;
  cfg.deposit_solids = false;
  ParcelPush push(cfg, g, 1);

  Parcels p;
  p.push_back(c.release_x_m, c.release_y_m, c.release_u, c.release_v, release_omega, 0);
  const double dt = SingleParcelTimeStep(c);
  std::vector<TrackPoint> track;
  const auto steps = static_cast<std::uint64_t>(std::ceil(c.end_time_s / dt - 1e-9));
  // A stability study (models.unguarded_stability_study) lifts the validator's explicit Euler
  // step rule, which otherwise is the guard of this scene: a diverging drag step throws the
  // parcel out of the column at hundreds of m/s before anything is non-finite. The scene then
  // stops a parcel faster than 100 times the largest speed it can physically have (the terminal
  // velocity w_t, the release speed, 1 m/s), as the gas solver bounds |u| by 100 max(U_g, 1 m/s).
  double speed_limit = INFINITY;
  if (c.models.unguarded_stability_study) {
    const double wt = TerminalVelocity(c.rho_s, c.rho_g, c.d_p, c.mu_g, c.gravity);
    speed_limit = 100.0 * std::max({wt, std::hypot(c.release_u, c.release_v), 1.0});
  }
  track.reserve(steps + 1);
  track.push_back({0.0, p.x[0], p.y[0], p.u[0], p.v[0], p.omega[0]});
  for (std::uint64_t s = 0; s < steps; ++s) {
    const double t = static_cast<double>(s) * dt;
    const double h = std::min(dt, c.end_time_s - t);
    // ParcelPush::Step in its parts, so that the speed is checked after the move and before the
    // outflow can remove a parcel that a diverging step threw out of the column.
    push.Move(p, f, h, s, t);
    const double speed = std::hypot(p.u[0], p.v[0]);
    if (!(speed <= speed_limit)) {
      std::ostringstream os;
      os.precision(6);
      os << "the parcel's speed " << speed << " m/s exceeds the bound " << speed_limit
         << " m/s = 100 max(w_t, release speed, 1 m/s) (drag integration "
         << (c.models.drag_integration == DragIntegration::kExplicitEuler ? "EXPLICIT_EULER"
                                                                          : "EXPONENTIAL")
         << " at dt = " << dt << " s = " << dt / StokesRelaxationTime(c.rho_s, c.d_p, c.mu_g)
         << " tau_p): the drag step diverged";
      throw DivergenceError(os.str(), s, t);  // the step that diverged, as the gas solver
    }
    push.DepositDrag(f, h);
    push.Exchange(p, h, s);
    push.DepositSolids(p, f);
    if (p.size() == 0) break;  // left through the top or the bottom
    track.push_back({t + h, p.x[0], p.y[0], p.u[0], p.v[0], p.omega[0]});
  }
  return track;
}

}  // namespace riser::solver
