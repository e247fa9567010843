// riser-server on loopback (in process, real gRPC stubs): metric queries per second with their
// p99 latency, on a store preloaded with 100 succeeded runs x 10 probes x 10 metrics, and
// submissions per second.
#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "riser/v1/service.grpc.pb.h"
#include "rpc/token_file.h"
#include "server/file_io.h"
#include "server/riser_service.h"

namespace {

namespace v1 = riser::v1;
const std::string kClient = "bench-client-token-0123456789";
const std::string kWorker = "bench-worker-token-0123456789";

std::string CaseText() {
  std::ifstream in(std::string(RISER_SOURCE_DIR) + "/cases/riser_demo.textproto");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// One server for the whole program, preloaded through the queue directly (faster than RPCs).
struct Bench {
  std::string dir;
  std::unique_ptr<riser::server::RiserServer> server;
  std::shared_ptr<grpc::Channel> channel;
  std::string ensemble;

  Bench() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "riser-bench-XXXXXX").string();
    dir = mkdtemp(tmpl.data());
    riser::server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.data_dir = dir;
    o.client_tokens = {kClient};
    o.worker_tokens = {kWorker};
    server = std::make_unique<riser::server::RiserServer>(o);
    channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server->port()),
                                  grpc::InsecureChannelCredentials());
    auto stub = v1::Riser::NewStub(channel);
    v1::SubmitEnsembleRequest req;
    req.set_case_textproto(CaseText());
    req.set_seed_count(100);
    v1::SubmitEnsembleResponse resp;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", riser::rpc::BearerValue(kClient));
    if (!stub->SubmitEnsemble(&ctx, req, &resp).ok()) throw std::runtime_error("submit failed");
    ensemble = resp.ensemble_id();
    auto& db = server->db();
    for (int k = 0; k < 100; ++k) {
      const auto l = db.Lease("bench", 1, 60000);
      std::vector<riser::store::MetricValue> metrics;
      for (int p = 0; p < 10; ++p) {
        for (int m = 0; m < 10; ++m) {
          metrics.push_back({std::string("p").append(std::to_string(p)),
                             std::string("m").append(std::to_string(m)), k + p + 0.1 * m});
        }
      }
      const std::string run_dir = dir + "/runs/run-" + std::to_string(l->run_id);
      std::filesystem::create_directories(run_dir);
      riser::store::StagedFile f{run_dir + "/result.h5.part", run_dir + "/result.h5", 1,
                                 riser::server::Sha256Hex("x")};
      std::ofstream(f.part_path) << "x";
      db.CompleteUpload(l->run_id, l->lease_token, f, metrics);
    }
  }
  ~Bench() {
    server.reset();
    std::filesystem::remove_all(dir);
  }
};

Bench& Instance() {
  static Bench b;
  return b;
}

// Per-iteration latencies of this thread; p50 and p99 reported as counters (microseconds).
void ReportLatency(benchmark::State& state, std::vector<double>& us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  // Averaged over the benchmark's threads (each reports its own percentiles).
  state.counters["p50_us"] = benchmark::Counter(us[us.size() / 2], benchmark::Counter::kAvgThreads);
  state.counters["p99_us"] = benchmark::Counter(us[std::min(us.size() - 1, us.size() * 99 / 100)],
                                                benchmark::Counter::kAvgThreads);
}

template <typename Fn>
void Timed(benchmark::State& state, Fn&& call) {
  std::vector<double> us;
  us.reserve(100000);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!call()) {
      state.SkipWithError("RPC failed");
      break;
    }
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  state.SetItemsProcessed(state.iterations());
  ReportLatency(state, us);
}

// One probe and metric of the ensemble: 100 rows (one per run).
void BM_QueryMetricsProbeMetric(benchmark::State& state) {
  auto& b = Instance();
  auto stub = v1::Riser::NewStub(b.channel);
  Timed(state, [&] {
    v1::QueryMetricsRequest q;
    q.set_ensemble_id(b.ensemble);
    q.set_probe("p3");
    q.set_metric("m7");
    v1::QueryMetricsResponse r;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", riser::rpc::BearerValue(kClient));
    return stub->QueryMetrics(&ctx, q, &r).ok() && r.rows_size() == 100;
  });
}
BENCHMARK(BM_QueryMetricsProbeMetric)->UseRealTime()->Threads(1)->Threads(8)->Threads(32);

// Every row of one run: 100 rows.
void BM_QueryMetricsOneRun(benchmark::State& state) {
  auto& b = Instance();
  auto stub = v1::Riser::NewStub(b.channel);
  int k = 0;
  Timed(state, [&] {
    v1::QueryMetricsRequest q;
    q.set_run_id("run-" + std::to_string(1 + (k++ % 100)));
    v1::QueryMetricsResponse r;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", riser::rpc::BearerValue(kClient));
    return stub->QueryMetrics(&ctx, q, &r).ok() && r.rows_size() == 100;
  });
}
BENCHMARK(BM_QueryMetricsOneRun)->UseRealTime()->Threads(1)->Threads(8);

// The ensemble statistics: 100 (probe, metric) rows.
void BM_GetEnsembleStats(benchmark::State& state) {
  auto& b = Instance();
  auto stub = v1::Riser::NewStub(b.channel);
  Timed(state, [&] {
    v1::GetEnsembleStatsRequest q;
    q.set_ensemble_id(b.ensemble);
    v1::EnsembleStats r;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", riser::rpc::BearerValue(kClient));
    return stub->GetEnsembleStats(&ctx, q, &r).ok() && r.stats_size() == 100;
  });
}
BENCHMARK(BM_GetEnsembleStats)->UseRealTime()->Threads(1)->Threads(8);

// Submissions of the demo case (validated, expanded, committed) with 1 and 10 seeds.
void BM_SubmitEnsemble(benchmark::State& state) {
  auto& b = Instance();
  auto stub = v1::Riser::NewStub(b.channel);
  const std::string text = CaseText();
  Timed(state, [&] {
    v1::SubmitEnsembleRequest req;
    req.set_case_textproto(text);
    req.set_seed_count(static_cast<std::uint32_t>(state.range(0)));
    v1::SubmitEnsembleResponse r;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", riser::rpc::BearerValue(kClient));
    return stub->SubmitEnsemble(&ctx, req, &r).ok();
  });
}
BENCHMARK(BM_SubmitEnsemble)->Arg(1)->Arg(10)->UseRealTime()->Threads(1)->Threads(4);

}  // namespace

BENCHMARK_MAIN();
