// Time per gas step (Sec. 3.1, Eq. 6-11) on the Table 1 riser (0.08 m x 1 m, U_g = 4.9 m/s, LES
// on) at 40 x 150, 80 x 300, 160 x 600 and 320 x 1200 cells, and its share in the pressure solve,
// for each pressure method, with eps_g fixed (the factorisation / preconditioner is reused) or
// changing every step (as with moving parcels: the operator is rebuilt every step).
//
// Run: OMP_NUM_THREADS=1 build-gas/bench/bench_gas --benchmark_counters_tabular=true
// (riser_solver links OpenMP; Eigen's CG would otherwise spin two threads on a loaded machine).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "solver/gas_pressure.h"
#include "solver/gas_solver.h"
#include "solver/riser_simulation.h"

namespace riser::solver {
namespace {

CaseParams RiserCase(int nx, int ny) {
  CaseParams p;
  p.scene = Scene::kRiser;
  p.width_m = 0.08;
  p.height_m = 1.0;
  p.nx = nx;
  p.ny = ny;
  p.rho_g = 1.2;
  p.mu_g = 1.5e-5;
  p.superficial_velocity = 4.9;
  p.outlet_pressure_pa = 101325.0;
  p.les_cv = 0.05;
  p.models.les = true;
  p.cfl = 0.5;
  return p;
}

// A solids-laden-looking void fraction, 0.95 .. 0.99, drifting with the phase.
void FillEps(GasFields& f, double phase) {
  const Grid& g = f.grid;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.xc(i) / g.width_m, y = g.yc(j) / g.height_m;
      f.eps_g[g.cell(i, j)] = 0.97 + 0.02 * std::sin(2 * std::numbers::pi * (3 * y - phase)) *
                                         std::cos(std::numbers::pi * x);
    }
  }
}

void BM_GasStep(benchmark::State& state) {
  const int nx = static_cast<int>(state.range(0));
  const auto method = static_cast<PressureMethod>(state.range(1));
  const bool varying = state.range(2) != 0;
  const CaseParams p = RiserCase(nx, nx * 15 / 4);
  const Grid g = GridOfCase(p);
  GasFields f(g);
  FillEps(f, 0.0);
  GasSolverOptions o;
  o.pressure_method = method;
  GasSolver gas(p, f, o);
  double t = 0;
  std::uint64_t n = 0;
  // Warm-up from plug flow: 100 steps, so that boundary layers and mu_t exist.
  gas.InitializeUniformFlow();
  for (int k = 0; k < 100; ++k) {
    if (varying) FillEps(f, t * 10);
    const double dt = gas.StableDt();
    gas.Step(dt, n++, t);
    t += dt;
  }
  double step_s = 0, pressure_s = 0, iterations = 0, steps = 0, refactors = 0, rel_residual = 0;
  for (auto _ : state) {
    if (varying) FillEps(f, t * 10);
    const double dt = gas.StableDt();
    gas.Step(dt, n++, t);
    t += dt;
    const GasStepStats& s = gas.last_stats();
    step_s += s.step_seconds;
    pressure_s += s.pressure_seconds;
    iterations += s.pressure_iterations;
    refactors += s.pressure_refactorized ? 1 : 0;
    rel_residual = std::max(rel_residual, s.pressure_relative_residual);
    steps += 1;
  }
  state.counters["cells"] = static_cast<double>(g.cells());
  state.counters["pressure_share"] = pressure_s / step_s;
  state.counters["pressure_ms"] = 1e3 * pressure_s / steps;
  state.counters["iterations"] = iterations / steps;
  state.counters["dt_us"] = 1e6 * gas.StableDt();
  state.counters["refactor_share"] = refactors / steps;
  state.counters["rel_residual"] = rel_residual;
  static const char* const kNames[] = {"ldlt",           "cg_ic",        "cg_diag",
                                       "cg_lagged_ldlt", "cg_separable", "cg_multigrid"};
  state.SetLabel(std::string(kNames[static_cast<int>(method)]) +
                 (varying ? "/eps_varying" : "/eps_fixed"));
}

// The plain CG variants are 10-60x slower than the factorisations (docs/gas.md); they run on the
// Table 1 grid only. 160 x 600 and 320 x 1200 run the two fastest methods only.
void Args(benchmark::internal::Benchmark* b) {
  for (int nx : {40, 80, 160, 320}) {
    for (int m : {0, 3, 4, 5, 1, 2}) {
      if (nx > 40 && (m == 1 || m == 2)) continue;
      if (nx > 80 && m != 4 && m != 5) continue;
      for (int v = 0; v < 2; ++v) b->Args({nx, m, v});
    }
  }
  b->ArgNames({"nx", "method", "eps_varying"})->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_GasStep)->Apply(Args);

// What sets GasPressureSystem::kFactorizationCostIterations: the time of one numeric LDLT
// factorisation of the pressure operator (40 x 150 and 80 x 300, the riser's eps_g) against one
// preconditioned CG iteration (the sparse product, the two triangular solves and the vector
// updates), and their ratio.
void BM_PressureFactorizationInIterations(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const int nx = static_cast<int>(state.range(0));
  const CaseParams p = RiserCase(nx, nx * 15 / 4);
  const Grid g = GridOfCase(p);
  GasFields f(g);
  FillEps(f, 0.3);
  GasPressureSystem sys(g, false, false, PressureMethod::kCgLaggedLdlt, 100);
  sys.SetVoidFraction(f.eps_g);
  const Eigen::SparseMatrix<double>& a = sys.matrix();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  ldlt.analyzePattern(a);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(a.rows(), -1.0, 1.0);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(a.rows()), d = b;
  double factor_s = 0, iteration_s = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    ldlt.factorize(a);
    const auto t1 = Clock::now();
    for (int k = 0; k < 10; ++k) {  // what LaggedCg does per iteration
      const Eigen::VectorXd ad = a * d;
      const double alpha = d.dot(b) / d.dot(ad);
      x += alpha * d;
      const Eigen::VectorXd r = b - alpha * ad;
      benchmark::DoNotOptimize(r.lpNorm<Eigen::Infinity>());
      const Eigen::VectorXd z = ldlt.solve(r);
      d = z + (r.dot(z) / (1.0 + b.dot(b))) * d;
    }
    const auto t2 = Clock::now();
    factor_s += std::chrono::duration<double>(t1 - t0).count();
    iteration_s += std::chrono::duration<double>(t2 - t1).count() / 10;
    benchmark::DoNotOptimize(x.data());
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["cells"] = static_cast<double>(g.cells());
  state.counters["nnz_L"] = static_cast<double>(ldlt.matrixL().nestedExpression().nonZeros());
  state.counters["factorize_ms"] = 1e3 * factor_s / n;
  state.counters["iteration_ms"] = 1e3 * iteration_s / n;
  state.counters["factorize_in_iterations"] = factor_s / iteration_s;
}
BENCHMARK(BM_PressureFactorizationInIterations)
    ->Arg(40)
    ->Arg(80)
    ->ArgName("nx")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace riser::solver

BENCHMARK_MAIN();
