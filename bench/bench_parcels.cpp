// Parcel push (Eq. 27 gathers, Eq. 12-17, walls, outflow/inflow, Eq. 10 and 28 deposition) per
// parcel on the Table 1 riser grid (40 x 150, 0.08 m x 1 m) with a sheared, non-uniform gas field.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "solver/drag_difelice.h"
#include "solver/fields.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"

namespace riser::solver {
namespace {

struct RiserSetup {
  Grid g;
  GasFields f;
  Parcels P;
  explicit RiserSetup(std::size_t n) : g(MakeGrid()), f(g) {
    for (int j = 0; j <= g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        const double xi = (i + 0.5) / g.nx;
        f.v[f.v_index(i, j)] = 6.0 * xi * (1 - xi) * 4.9 + 0.5 * std::sin(10.0 * j * g.dy());
      }
    }
    for (std::size_t k = 0; k < f.u.size(); ++k) f.u[k] = 0.3 * std::sin(0.013 * k);
    for (int j = 0; j < g.ny; ++j) {
      for (int i = 0; i < g.nx; ++i) {
        f.p[g.cell(i, j)] = 1e5 + 40.0 * (1.0 - g.yc(j)) + 2.0 * std::cos(30.0 * g.xc(i));
      }
    }
    std::mt19937_64 gen(1);
    std::uniform_real_distribution<double> ux(0, g.width_m), uy(0.05, 0.95), uv(-2, 2);
    P.reserve(n + 1000);
    for (std::size_t k = 0; k < n; ++k) {
      P.push_back(ux(gen), uy(gen), uv(gen), 3.0 + uv(gen), 100 * uv(gen), k);
    }
  }
  static Grid MakeGrid() {
    Grid g;
    g.nx = 40;
    g.ny = 150;
    g.width_m = 0.08;
    g.height_m = 1.0;
    return g;
  }
};

void BM_ParcelStep(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  RiserSetup s(n);
  ParcelPushConfig cfg;
  cfg.real_per_parcel = 100;
  cfg.inflow_parcels_per_s = 1e4;  // Table 1 feed
  cfg.inlet_velocity = 3.0;
  ParcelPush push(cfg, s.g, n);
  std::uint64_t step = 0;
  std::int64_t processed = 0;
  const double dt = 1e-4;  // parcels move <= 1 mm per step: the population stays ~n
  for (auto _ : state) {
    processed += static_cast<std::int64_t>(s.P.size());
    push.Step(s.P, s.f, dt, step, step * dt);
    ++step;
    benchmark::DoNotOptimize(s.f.drag_x.data());
  }
  state.SetItemsProcessed(processed);
  // Inverted rate of (parcels x 1e-9): wall nanoseconds per parcel and step.
  state.counters["ns_per_parcel"] =
      benchmark::Counter(static_cast<double>(processed) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
#ifdef _OPENMP
  state.counters["threads"] = omp_get_max_threads();
#endif
}
BENCHMARK(BM_ParcelStep)
    ->Arg(10000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The drag law alone (DiFeliceDragCoefficientBlock) over riser-like inputs: eps_g in [0.37, 1),
// slip up to 10 m/s. Reports nanoseconds per parcel.
void BM_DragLawBlock(benchmark::State& state) {
  constexpr int kBlocks = 64;
  std::mt19937_64 gen(2);
  std::uniform_real_distribution<double> ue(0.37, 1.0), us(0.0, 10.0);
  alignas(16) double eps[kBlocks][kDragBlock], slip_sq[kBlocks][kDragBlock], k[kBlocks][kDragBlock];
  for (int b = 0; b < kBlocks; ++b) {
    for (int q = 0; q < kDragBlock; ++q) {
      eps[b][q] = ue(gen);
      const double w = us(gen);
      slip_sq[b][q] = w * w;
    }
  }
  std::int64_t processed = 0;
  for (auto _ : state) {
    for (int b = 0; b < kBlocks; ++b) {
      DiFeliceDragCoefficientBlock(1.2e-4, 1.2, 1.8e-5, eps[b], slip_sq[b], k[b]);
    }
    benchmark::DoNotOptimize(k[0][0]);
    processed += kBlocks * kDragBlock;
  }
  state.SetItemsProcessed(processed);
  state.counters["ns_per_parcel"] =
      benchmark::Counter(static_cast<double>(processed) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_DragLawBlock);

}  // namespace
}  // namespace riser::solver

BENCHMARK_MAIN();
