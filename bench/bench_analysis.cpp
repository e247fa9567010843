// Cost of the probe-signal analysis of `riser analyze` and of the worker's per-probe analysis:
// Soong's clusters, the Welch PSD, the db4 multi-resolution analysis and the whole analysis with
// its noise null model, per signal length.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "analysis/clusters.h"
#include "analysis/signal_analysis.h"
#include "analysis/spectrum.h"
#include "analysis/wavelet.h"

namespace {

// eps_s-like record: baseline, a slow wave and noise.
std::vector<double> Signal(std::size_t n) {
  std::mt19937_64 gen(1);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = 0.03 + 0.01 * std::sin(2 * std::numbers::pi * static_cast<double>(i) / 150.0) +
           0.005 * (static_cast<double>(gen() >> 11) * 0x1.0p-53 - 0.5);
  return x;
}

void BM_Clusters(benchmark::State& state) {
  const auto x = Signal(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(riser::analysis::DetectClusters(x, 100.0));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Clusters)->Arg(1 << 12)->Arg(1 << 16)->Arg(1 << 20);

void BM_WelchPsd(benchmark::State& state) {
  const auto x = Signal(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(riser::analysis::WelchPsd(x, 100.0));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_WelchPsd)->Arg(1 << 12)->Arg(1 << 16)->Arg(1 << 20);

// The full MRA: one forward transform and L + 1 single-band reconstructions.
void BM_MultiResolutionDb4L7(benchmark::State& state) {
  const auto x = Signal(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(riser::analysis::MultiResolution(x, 100.0));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_MultiResolutionDb4L7)->Arg(1 << 12)->Arg(1 << 16)->Arg(1 << 20);

// The whole per-probe analysis of a result: clusters, both spectra, the MRA and the noise null
// model (200 permuted copies, each with its clusters, level energies and both spectra). 1331
// samples: 10 s at 133.12 Hz; 10650: 10 s at 1064.96 Hz.
void BM_AnalyzeSignalWithNull(benchmark::State& state) {
  const auto x = Signal(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(riser::analysis::AnalyzeSignal(x, 133.12));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_AnalyzeSignalWithNull)->Arg(1331)->Arg(10650)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
