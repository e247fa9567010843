#include "solver/scene_single_parcel.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "solver/drag_difelice.h"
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
  track.reserve(steps + 1);
  track.push_back({0.0, p.x[0], p.y[0], p.u[0], p.v[0], p.omega[0]});
  for (std::uint64_t s = 0; s < steps; ++s) {
    const double t = static_cast<double>(s) * dt;
    const double h = std::min(dt, c.end_time_s - t);
    push.Step(p, f, h, s, t);
    if (p.size() == 0) break;  // left through the top or the bottom
    track.push_back({t + h, p.x[0], p.y[0], p.u[0], p.v[0], p.omega[0]});
  }
  return track;
}

}  // namespace riser::solver
