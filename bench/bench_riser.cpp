// Cost of one coupled riser step on the demo case, split into gas, push, collide and deposit, in
// parcel-steps per second and simulated seconds per wall-clock second. The riser is first run to
// a loaded state (parcels through the whole height) so the step measured is a typical one.
#include <benchmark/benchmark.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <memory>
#include <string>

#include "casespec/case_file.h"
#include "casespec/translate.h"
#include "solver/riser_simulation.h"

namespace {

using riser::solver::RiserSimulation;

std::unique_ptr<RiserSimulation> LoadedDemo(double real_per_parcel_scale) {
  auto r =
      riser::casespec::ReadCaseFile(std::string(RISER_SOURCE_DIR) + "/cases/riser_demo.textproto");
  if (!r.ok()) throw std::runtime_error(r.errors[0].ToString());
  auto p = riser::casespec::ToSolverParams(r.value);
  // Same solids flux with more, lighter parcels: weight / scale, inflow x scale.
  p.real_per_parcel /= real_per_parcel_scale;
  p.inflow_parcels_per_s *= real_per_parcel_scale;
  auto sim = std::make_unique<RiserSimulation>(p);
  while (sim->time_s() < 0.3) sim->Step(sim->NextDt());
  return sim;
}

void BM_RiserCoupledStep(benchmark::State& state) {
#ifdef _OPENMP
  omp_set_num_threads(static_cast<int>(state.range(1)));
#endif
  auto sim = LoadedDemo(static_cast<double>(state.range(0)));
  const auto before = sim->timings();
  const double t0 = sim->time_s();
  std::size_t parcel_steps = 0;
  for (auto _ : state) {
    parcel_steps += sim->parcels().size();
    sim->Step(sim->NextDt());
  }
  const auto& t = sim->timings();
  const double gas = t.gas_s - before.gas_s, push = t.push_s - before.push_s;
  const double collide = t.collide_s - before.collide_s, deposit = t.deposit_s - before.deposit_s;
  const double total = gas + push + collide + deposit;
  state.counters["parcels"] = static_cast<double>(sim->parcels().size());
  state.counters["parcel_steps_per_s"] =
      benchmark::Counter(static_cast<double>(parcel_steps), benchmark::Counter::kIsRate);
  state.counters["share_gas"] = gas / total;
  state.counters["share_push"] = push / total;
  state.counters["share_collide"] = collide / total;
  state.counters["share_deposit"] = deposit / total;
  state.counters["sim_s_per_wall_s"] = (sim->time_s() - t0) / total;
}

// Demo weight (1e4 real per parcel, ~2e3 parcels), and 10x, 100x more parcels; 1 and 2 threads.
BENCHMARK(BM_RiserCoupledStep)
    ->ArgsProduct({{1, 10, 100}, {1, 2}})
    ->ArgNames({"parcel_scale", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
