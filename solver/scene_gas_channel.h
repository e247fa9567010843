// The gas_channel scene: the gas phase alone (no particles, eps_g = 1) in the riser geometry, run
// to a steady state. With a laminar Reynolds number it is plane Poiseuille flow downstream of the
// entrance: u_max / u_mean = 3/2 and dp/dy = -12 mu U / W^2 - rho_g g.
#pragma once

#include <cstdint>
#include <vector>

#include "solver/case_params.h"
#include "solver/gas_solver.h"

namespace riser::solver {

struct GasChannelOptions {
  // Steady when the largest acceleration, made dimensionless with the flow-through time H / U_g,
  // max |v^{n+1} - v^n| / dt * H / U_g^2, falls below this [-].
  double steady_tolerance = 1e-7;
  int history_every = 10;      // record every n-th step in the history
  bool start_uniform = false;  // true: start from plug flow U_g; false: from rest (the paper)
  GasSolverOptions solver;
};

struct GasChannelSample {
  std::uint64_t step = 0;
  double time_s = 0;
  double dt_s = 0;
  double residual = 0;         // max |dv/dt| H / U_g^2 [-]
  double inflow_kg_s_m = 0;    // [kg/(s m)]
  double outflow_kg_s_m = 0;   // [kg/(s m)]
  double divergence_linf = 0;  // [1/s]
  int pressure_iterations = 0;
};

struct GasChannelResult {
  bool steady = false;  // reached steady_tolerance before end_time_s
  std::uint64_t steps = 0;
  double time_s = 0;
  std::vector<double> x_m;       // cell-centre x [m], nx values
  std::vector<double> v_outlet;  // v at the cell centres of the last row (mean of its faces) [m/s]
  std::vector<double> y_m;       // cell-centre y [m], ny values
  std::vector<double> p_mean;    // width-averaged pressure per row [Pa]
  double max_divergence_linf = 0;   // largest continuity residual over all steps [1/s]
  double max_divergence_ratio = 0;  // largest divergence_linf / divergence_before over all steps
  std::vector<GasChannelSample> history;
};

// Runs the channel of params (scene kGasChannel or kRiser geometry; particles ignored) from t = 0
// until steady or params.end_time_s. fields receives the final state. Throws DivergenceError.
GasChannelResult RunGasChannel(const CaseParams& params, GasFields& fields,
                               const GasChannelOptions& options = {});

}  // namespace riser::solver
