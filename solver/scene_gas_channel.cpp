#include "solver/scene_gas_channel.h"

#include <algorithm>
#include <cmath>

namespace riser::solver {

GasChannelResult RunGasChannel(const CaseParams& params, GasFields& fields,
                               const GasChannelOptions& options) {
  GasSolver gas(params, fields, options.solver);
  if (options.start_uniform) gas.InitializeUniformFlow();
  const Grid& g = fields.grid;
  const double u_ref = std::max(std::abs(params.superficial_velocity), 1e-12);
  const double scale = params.height_m / (u_ref * u_ref);

  GasChannelResult r;
  std::vector<double> v_old = fields.v;
  std::vector<double> u_old = fields.u;
  double t = 0;
  std::uint64_t step = 0;
  while (t < params.end_time_s) {
    const double dt = std::min(gas.CaseDt(), params.end_time_s - t);
    gas.Step(dt, step, t);
    double dv = 0;
    for (std::size_t k = 0; k < v_old.size(); ++k)
      dv = std::max(dv, std::abs(fields.v[k] - v_old[k]));
    for (std::size_t k = 0; k < u_old.size(); ++k)
      dv = std::max(dv, std::abs(fields.u[k] - u_old[k]));
    v_old = fields.v;
    u_old = fields.u;
    t += dt;
    ++step;
    const GasStepStats& s = gas.last_stats();
    const double residual = dv / dt * scale;
    r.max_divergence_linf = std::max(r.max_divergence_linf, s.divergence_linf);
    if (s.divergence_before > 0) {
      r.max_divergence_ratio =
          std::max(r.max_divergence_ratio, s.divergence_linf / s.divergence_before);
    }
    if (options.history_every > 0 &&
        step % static_cast<std::uint64_t>(options.history_every) == 0) {
      r.history.push_back({step, t, dt, residual, s.inflow_kg_s_m, s.outflow_kg_s_m,
                           s.divergence_linf, s.pressure_iterations});
    }
    if (step > 10 && residual < options.steady_tolerance) {
      r.steady = true;
      break;
    }
  }
  r.steps = step;
  r.time_s = t;
  for (int i = 0; i < g.nx; ++i) {
    r.x_m.push_back(g.xc(i));
    r.v_outlet.push_back(
        0.5 * (fields.v[fields.v_index(i, g.ny - 1)] + fields.v[fields.v_index(i, g.ny)]));
  }
  for (int j = 0; j < g.ny; ++j) {
    r.y_m.push_back(g.yc(j));
    double pm = 0;
    for (int i = 0; i < g.nx; ++i) pm += fields.p[g.cell(i, j)];
    r.p_mean.push_back(pm / g.nx);
  }
  return r;
}

}  // namespace riser::solver
