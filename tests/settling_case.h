// The Table 1 particle (d = 0.1 mm, rho_s = 1700 kg/m3) released from rest in still air, high in
// a tall single-parcel column so that it settles for the whole run: the drag-integration case of
// the stability map (bench/stability_map.cpp) and its tests (tests/stability_test.cpp).
#pragma once

#include "solver/case_params.h"

namespace riser::solver::testing {

// Fixed step dt_s up to end_s with the given scheme; the column is height_m tall and the parcel
// starts 1 m below its top.
inline CaseParams SettlingCase(double dt_s, double end_s, DragIntegration scheme, double height_m) {
  CaseParams c;
  c.scene = Scene::kSingleParcel;
  c.width_m = 0.08;
  c.height_m = height_m;
  c.nx = 4;
  c.ny = 10;
  c.d_p = 1e-4;
  c.rho_s = 1700;
  c.rho_g = 1.2;
  c.mu_g = 1.5e-5;
  c.gravity = 9.81;
  c.release_x_m = 0.04;
  c.release_y_m = height_m - 1.0;
  c.end_time_s = end_s;
  c.adaptive_dt = false;
  c.fixed_dt_s = dt_s;
  c.models.drag_integration = scheme;
  return c;
}

}  // namespace riser::solver::testing
