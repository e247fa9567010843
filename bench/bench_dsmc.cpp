// DSMC throughput on the box_cooling scene: sort + collide + move, in parcel-steps per second
// (items_per_second). Elastic smooth spheres at eps_s = 0.05 (stationary, 0.07 collisions per
// parcel per step as SPARTA's bench/in.collide), 16 parcels per cell, 2 x 2 sub-cells, cells of
// half a mean free path; the figures and the SPARTA in.collide anchor are in docs/dsmc.md
// (Throughput). Each case also reports the parcel-steps per second per core, the share of each
// phase of the step (sort, free flight, collisions) and the heap and resident bytes per parcel
// (bench_context.h).
//   bench_dsmc --benchmark_filter=Step        full steps, 1 thread
//   bench_dsmc --benchmark_filter=Threads2    full steps, 2 threads (real time)
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <numbers>

#include "bench/bench_context.h"
#include "solver/radial_distribution.h"
#include "solver/scene_box.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {
namespace {

constexpr double kD = 1e-4;
constexpr double kEps = 0.05;
constexpr double kCollisionsPerStep = 0.07;

CaseParams BenchCase(std::int64_t parcels, CollisionScheme scheme) {
  const int side = static_cast<int>(std::lround(std::sqrt(parcels / 16.0)));
  const double g0 = RadialDistributionG0(kEps, 0.63);
  const double cell = 0.5 * kD / (6.0 * kEps * g0);
  CaseParams p;
  p.seed = 1;
  p.nx = p.ny = side;
  p.width_m = p.height_m = side * cell;
  p.depth_model = DepthModel::kSlab;
  p.depth_m = 1e-3;
  p.subcells_x = p.subcells_y = 2;
  p.d_p = kD;
  p.e_pp = 1.0;
  p.mu_f = 0.0;
  p.beta0 = -1.0;
  p.real_per_parcel = kEps * p.width_m * p.height_m * p.depth_m /
                      (static_cast<double>(parcels) * (std::numbers::pi / 6.0) * kD * kD * kD);
  p.box_eps_s = kEps;
  p.box_theta = 1.0;
  p.models.collisions = scheme;
  p.models.radial_distribution = true;
  return p;
}

double BenchDt(const CaseParams& p) {
  const double n = kEps / ((std::numbers::pi / 6.0) * kD * kD * kD);
  const double nu = n * std::numbers::pi * kD * kD * RadialDistributionG0(kEps, 0.63) *
                    std::sqrt(std::numbers::pi * p.box_theta);
  return kCollisionsPerStep / nu;
}

void SetThreads(int t) {
#ifdef _OPENMP
  omp_set_num_threads(t);
#else
  (void)t;
#endif
}

void RunSteps(benchmark::State& state, CollisionScheme scheme, SortMode mode, int threads) {
  SetThreads(threads);
  const CaseParams p = BenchCase(state.range(0), scheme);
  DsmcSettings set;
  set.sort_mode = mode;
  const auto m0 = riser::bench::MemoryMark::Now();
  BoxCooling box(p, set);
  const double dt = BenchDt(p);
  for (int s = 0; s < 3; ++s) box.Step(dt);  // warm up: arrays sorted, buffers sized
  const auto m1 = riser::bench::MemoryMark::Now();
  const auto c0 = box.dsmc().totals().parcel_collisions;
  const auto s0 = box.step();
  const BoxTimings before = box.timings();
  for (auto _ : state) box.Step(dt);
  const std::size_t end_heap = riser::bench::HeapBytes();
  const double steps = static_cast<double>(box.step() - s0);
  const double m = static_cast<double>(box.parcels().size());
  state.SetItemsProcessed(static_cast<std::int64_t>(steps * m));
  state.counters["parcel_steps_per_s_per_core"] =
      benchmark::Counter(steps * m / threads, benchmark::Counter::kIsRate);
  state.counters["coll_per_parcel_step"] =
      static_cast<double>(box.dsmc().totals().parcel_collisions - c0) / (steps * m);
  state.counters["parcels"] = m;
  const BoxTimings& t = box.timings();
  const double sort = t.sort_s - before.sort_s, move = t.move_s - before.move_s;
  const double collide = t.collide_s - before.collide_s;
  const double total = sort + move + collide;
  state.counters["share_sort"] = total > 0 ? sort / total : 0.0;
  state.counters["share_move"] = total > 0 ? move / total : 0.0;
  state.counters["share_collide"] = total > 0 ? collide / total : 0.0;
  // Everything the box holds (parcels, sort, DSMC scratch, the per-cell counters at 16 parcels
  // per cell) per parcel, after the warm-up and after the loop.
  state.counters["heap_bytes_per_parcel"] = riser::bench::BytesPer(m1.heap, m0.heap, m);
  state.counters["heap_bytes_per_parcel_end"] = riser::bench::BytesPer(end_heap, m0.heap, m);
  state.counters["rss_bytes_per_parcel"] = riser::bench::BytesPer(m1.rss, m0.rss, m);
  SetThreads(1);
}

void BM_StepNanbuPermute(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kModifiedNanbu, SortMode::kPermuteParcels, 1);
}
void BM_StepNanbuIndex(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kModifiedNanbu, SortMode::kIndexOnly, 1);
}
void BM_StepNtcPermute(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kNtc, SortMode::kPermuteParcels, 1);
}
void BM_StepNtcIndex(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kNtc, SortMode::kIndexOnly, 1);
}
void BM_StepMoveSortOnly(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kNone, SortMode::kPermuteParcels, 1);
}
void BM_Threads2NanbuPermute(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kModifiedNanbu, SortMode::kPermuteParcels, 2);
}
void BM_Threads2NtcPermute(benchmark::State& s) {
  RunSteps(s, CollisionScheme::kNtc, SortMode::kPermuteParcels, 2);
}

#define RISER_DSMC_SIZES ->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)
BENCHMARK(BM_StepNanbuPermute) RISER_DSMC_SIZES;
BENCHMARK(BM_StepNanbuIndex) RISER_DSMC_SIZES;
BENCHMARK(BM_StepNtcPermute) RISER_DSMC_SIZES;
BENCHMARK(BM_StepNtcIndex) RISER_DSMC_SIZES;
BENCHMARK(BM_StepMoveSortOnly) RISER_DSMC_SIZES;
BENCHMARK(BM_Threads2NanbuPermute) RISER_DSMC_SIZES->UseRealTime();
BENCHMARK(BM_Threads2NtcPermute) RISER_DSMC_SIZES->UseRealTime();

}  // namespace
}  // namespace riser::solver

int main(int argc, char** argv) { return riser::bench::RunBenchmarks(argc, argv); }
