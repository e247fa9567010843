// Cost of one coupled riser step on the demo case, split into gas, push, sort, collide, deposit
// and sampling, in parcel-steps per second and simulated seconds per wall-clock second. The riser
// is first run to a loaded state (parcels through the whole height) so the step measured is a
// typical one; the sampler samples at the case's rate, as in a run after the averaging start.
// Besides the speed (in all and per core), each case reports the heap and resident bytes the
// simulation holds per parcel, and the heap bytes of its grid part per cell (bench_context.h).
#include <benchmark/benchmark.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include "bench/bench_context.h"
#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"

namespace {

using riser::solver::RiserSimulation;

riser::solver::CaseParams DemoParams(double real_per_parcel_scale) {
  auto r =
      riser::casespec::ReadCaseFile(std::string(RISER_SOURCE_DIR) + "/cases/riser_demo.textproto");
  if (!r.ok()) throw std::runtime_error(r.errors[0].ToString());
  auto p = riser::casespec::ToSolverParams(r.value);
  // Same solids flux with more, lighter parcels: weight / scale, inflow x scale.
  p.real_per_parcel /= real_per_parcel_scale;
  p.inflow_parcels_per_s *= real_per_parcel_scale;
  p.averaging_start_s = 0;
  return p;
}

// Heap bytes of the grid's part of a simulation of p: a twin without inflow (no parcels, nothing
// reserved for them) after one step, when the gas solver has built its state. The deposits'
// per-chunk bands are not in it (no parcels, no chunks).
double GridHeapBytes(riser::solver::CaseParams p) {
  p.inflow_parcels_per_s = 0;
  const auto m0 = riser::bench::MemoryMark::Now();
  RiserSimulation twin(p);
  twin.Step(twin.NextDt());
  return static_cast<double>(riser::bench::HeapBytes()) - static_cast<double>(m0.heap);
}

// range(0): parcel scale (1 = the demo's 100 real particles per parcel, Table 1's weight; 100 =
// every real particle a parcel), range(1): threads.
void BM_RiserCoupledStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
#ifdef _OPENMP
  omp_set_num_threads(threads);
#endif
  const auto p = DemoParams(static_cast<double>(state.range(0)));
  // Memory: the grid's part, then before the simulation, loaded, and after the timing loop with
  // the sampler.
  const double grid_bytes = GridHeapBytes(p);
  const auto m0 = riser::bench::MemoryMark::Now();
  auto sim = std::make_unique<RiserSimulation>(p);
  while (sim->time_s() < 0.3) sim->Step(sim->NextDt());
  const auto m1 = riser::bench::MemoryMark::Now();
  const double loaded_parcels = static_cast<double>(sim->parcels().size());
  riser::solver::RiserSampler sampler(p, sim->fields().grid);
  const auto before = sim->timings();
  const double t0 = sim->time_s();
  std::size_t parcel_steps = 0;
  double sampling = 0;
  double pressure_iterations = 0, refactorizations = 0, pressure_s = 0;
  for (auto _ : state) {
    parcel_steps += sim->parcels().size();
    const double dt = sim->NextDt();
    sim->Step(dt);
    const auto& g = sim->gas().last_stats();
    pressure_iterations += g.pressure_iterations;
    refactorizations += g.pressure_refactorized ? 1 : 0;
    pressure_s += g.pressure_seconds;
    const auto s0 = std::chrono::steady_clock::now();
    sampler.AfterStep(sim->time_s(), dt, sim->fields(), sim->parcels(), &sim->dsmc());
    sampling += std::chrono::duration<double>(std::chrono::steady_clock::now() - s0).count();
  }
  const std::size_t end_heap = riser::bench::HeapBytes();
  const auto& t = sim->timings();
  const double gas = t.gas_s - before.gas_s, push = t.push_s - before.push_s;
  const double sort = t.sort_s - before.sort_s, collide = t.collide_s - before.collide_s;
  const double deposit = t.deposit_s - before.deposit_s;
  const double total = gas + push + sort + collide + deposit + sampling;
  const double parcels = static_cast<double>(sim->parcels().size());
  state.counters["parcels"] = parcels;
  state.counters["parcel_steps_per_s"] =
      benchmark::Counter(static_cast<double>(parcel_steps), benchmark::Counter::kIsRate);
  state.counters["parcel_steps_per_s_per_core"] =
      benchmark::Counter(static_cast<double>(parcel_steps) / threads, benchmark::Counter::kIsRate);
  state.counters["share_gas"] = gas / total;
  state.counters["share_push"] = push / total;
  state.counters["share_sort"] = sort / total;
  state.counters["share_collide"] = collide / total;
  state.counters["share_deposit"] = deposit / total;
  state.counters["share_sample"] = sampling / total;
  state.counters["sim_s_per_wall_s"] = (sim->time_s() - t0) / total;
  // The gas share in detail: CG iterations and LDLT refactorisations of the pressure system per
  // step, and the pressure solve's part of the gas time.
  const double steps = static_cast<double>(state.iterations());
  state.counters["gas_cg_iterations"] = pressure_iterations / steps;
  state.counters["gas_refactorizations"] = refactorizations / steps;
  state.counters["gas_pressure_share"] = gas > 0 ? pressure_s / gas : 0.0;
  // Memory of the loaded simulation per parcel: heap in all, heap net of the grid's part, and
  // resident; the grid's part per cell; and the heap per parcel after the loop, the sampler's
  // per-cell sums and its samples included.
  const double loaded_heap = static_cast<double>(m1.heap) - static_cast<double>(m0.heap);
  state.counters["heap_bytes_per_parcel"] = loaded_heap / loaded_parcels;
  state.counters["heap_bytes_per_parcel_net"] = (loaded_heap - grid_bytes) / loaded_parcels;
  state.counters["rss_bytes_per_parcel"] = riser::bench::BytesPer(m1.rss, m0.rss, loaded_parcels);
  state.counters["heap_bytes_per_cell"] =
      grid_bytes / static_cast<double>(sim->fields().grid.cells());
  state.counters["heap_bytes_per_parcel_end"] = riser::bench::BytesPer(end_heap, m0.heap, parcels);
}

// The demo's weight (100 real particles per parcel, ~2.5e3 parcels), and 10x, 40x (~1e5 parcels,
// the count of the SPARTA reference in docs/performance.md) and 100x (every real particle a parcel,
// ~2.5e5 parcels) more parcels; 1 and 2 threads.
BENCHMARK(BM_RiserCoupledStep)
    ->ArgsProduct({{1, 10, 40, 100}, {1, 2}})
    ->ArgNames({"parcel_scale", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// About 1e6 parcels, the second SPARTA reference point (docs/performance.md): the same solids flux
// at a quarter of a real particle per parcel. The case format refuses weights below one (a parcel
// stands for at least one real particle); the bench sets the solver parameter directly, since what
// it measures is the cost per parcel. The collision probability, the deposits and the drag reaction
// all scale with the weight, so the step does the same work per parcel as at the weights a case may
// have.
BENCHMARK(BM_RiserCoupledStep)
    ->ArgsProduct({{400}, {1, 2}})
    ->ArgNames({"parcel_scale", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) { return riser::bench::RunBenchmarks(argc, argv); }
