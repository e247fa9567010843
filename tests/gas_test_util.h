// Shared set-up of the gas tests.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/gas_pressure.h"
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

// The direct (LDLT) solution of the pressure system of eps_g with an outlet, walls or periodic
// in x.
inline Eigen::VectorXd DirectPressure(const Grid& g, bool periodic_x,
                                      const std::vector<double>& eps, const Eigen::VectorXd& b) {
  GasPressureSystem direct(g, periodic_x, false, PressureMethod::kLdlt, 1);
  direct.SetVoidFraction(eps);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(b.size());
  direct.Solve(b, p, 0.0);
  return p;
}

}  // namespace riser::solver::testing
