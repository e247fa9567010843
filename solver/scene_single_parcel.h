// Scene `single_parcel`: one tracked parcel released at (release_x_m, release_y_m) with velocity
// (release_u, release_v) in still gas. The gas is frozen (no grid solve): zero velocity, eps_g = 1,
// hydrostatic pressure p = outlet_pressure + rho_g g (H - y), so the parcel feels drag, buoyancy
// and gravity of Eq. (12), spin decay (corrected Eq. 17) and the side walls (Eq. 30-31).
#pragma once

#include <vector>

#include "solver/case_params.h"

namespace riser::solver {

// One sample of the tracked parcel.
struct TrackPoint {
  double t_s = 0;    // time [s]
  double x_m = 0;    // lateral position [m]
  double y_m = 0;    // height [m]
  double u = 0;      // lateral velocity [m/s]
  double v = 0;      // vertical velocity [m/s]
  double omega = 0;  // angular velocity [rad/s]
};

// Time step of the scene: fixed_dt_s when the case is not adaptive, else dt_max_s, else tau_p / 20.
double SingleParcelTimeStep(const CaseParams& c);

// Runs the scene to end_time_s (or until the parcel leaves through the top or bottom) and returns
// the trajectory, one point per step including t = 0. release_omega [rad/s] is the initial spin
// (CaseParams has no field for it; 0 by default).
std::vector<TrackPoint> RunSingleParcel(const CaseParams& c, double release_omega = 0.0);

}  // namespace riser::solver
