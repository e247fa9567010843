// The small riser the sampler tests measure in (probe_window_test, granular_sampling_test): its
// parameters, grid, probe windows and a regular lattice of parcels.
#pragma once

#include <cstdint>

#include "solver/case_params.h"
#include "solver/grid.h"
#include "solver/parcels.h"

namespace riser::solver::testing {

// A 2 cm x 20 cm riser of 10 x 20 cells (dx = 2 mm, dy = 10 mm), slab of depth 1 cm, 10 real
// particles per parcel, sampled at 100 Hz (T = 10 ms) from t = 0.
inline CaseParams SmallCase() {
  CaseParams p;
  p.scene = Scene::kRiser;
  p.nx = 10;
  p.ny = 20;
  p.width_m = 0.02;
  p.height_m = 0.2;
  p.d_p = 1e-4;
  p.rho_s = 1700;
  p.real_per_parcel = 10;
  p.depth_model = DepthModel::kSlab;
  p.depth_m = 0.01;
  p.eps_s_max = 0.63;
  p.sample_rate_hz = 100;
  p.averaging_start_s = 0;
  return p;
}

inline Grid GridOf(const CaseParams& p) {
  Grid g;
  g.nx = p.nx;
  g.ny = p.ny;
  g.width_m = p.width_m;
  g.height_m = p.height_m;
  return g;
}

inline Probe CellProbe(const char* name, double x, double y) {
  Probe p;
  p.name = name;
  p.x_m = x;
  p.y_m = y;
  return p;
}

inline Probe Rect(const char* name, double x, double y, double w, double h,
                  ProbeAveraging avg = ProbeAveraging::kSampleInterval) {
  Probe p = CellProbe(name, x, y);
  p.window = ProbeWindow::kRectangle;
  p.width_m = w;
  p.height_m = h;
  p.averaging = avg;
  return p;
}

// Four parcels per cell on a regular lattice at (k + 1/2) dx / 2, all with velocity (u, v): the
// bilinear deposit then gives every cell node exactly four parcels (the midpoint rule is exact on
// the tent's linear pieces, and the wall nodes fold their half-strips back).
inline Parcels LatticeParcels(const Grid& g, double u, double v) {
  Parcels parcels;
  std::uint64_t id = 0;
  for (int j = 0; j < 2 * g.ny; ++j)
    for (int i = 0; i < 2 * g.nx; ++i)
      parcels.push_back((i + 0.5) * g.dx() / 2, (j + 0.5) * g.dy() / 2, u, v, 0.0, id++);
  return parcels;
}

}  // namespace riser::solver::testing
