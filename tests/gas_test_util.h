// Shared set-up of the gas tests.
#pragma once

#include "solver/grid.h"

namespace riser::solver::testing {

// An nx x ny grid over w x h metres, periodic in x and/or y as asked.
inline Grid MakeGrid(int nx, int ny, double w, double h, bool px, bool py) {
  Grid g;
  g.nx = nx;
  g.ny = ny;
  g.width_m = w;
  g.height_m = h;
  g.periodic_x = px;
  g.periodic_y = py;
  return g;
}

}  // namespace riser::solver::testing
