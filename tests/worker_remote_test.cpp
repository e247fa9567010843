// What the lease loop builds on: the local runner's hooks (progress per step, a graceful stop that
// checkpoints, an abort that writes nothing) and the metric rows read back from a result file.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "analysis/statistics.h"
#include "case_probes.h"
#include "result_compare.h"
#include "store/h5_file.h"
#include "worker/local_run.h"
#include "worker/remote_worker.h"
#include "worker/result_metrics.h"

namespace riser::worker {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("riser_worker_remote_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A riser small enough to run in about a second.
LocalRunOptions Small(const std::string& out) {
  LocalRunOptions o;
  o.case_path = std::string(RISER_SOURCE_DIR) + "/cases/riser_demo.textproto";
  o.overrides = {"grid.nx=10",
                 "grid.ny=30",
                 "geometry.height_m=0.3",
                 "time.end_s=0.3",
                 "time.averaging_start_s=0.1",
                 "output.snapshot_interval_s=0.1"};
  for (const auto& p : riser::testing::CaseProbesWithin(0.08, 0.3)) o.overrides.push_back(p);
  o.seed = 11;
  o.out_path = out;
  o.progress = false;
  return o;
}

int Compare(const std::string& a, const std::string& b) {
  return riser::testing::CompareResults(a, b);
}

TEST(WorkerRemote, MetricRowsAreTheResultFilesNumbers) {
  const auto dir = TempDir("metrics");
  const std::string out = (dir / "run.h5").string();
  std::uint64_t last_step = 0;
  double last_t = 0, end = 0;
  LocalRunOptions o = Small(out);
  o.on_step = [&](std::uint64_t step, double t, double e) {
    EXPECT_EQ(step, last_step + 1);
    EXPECT_GT(t, last_t);
    last_step = step;
    last_t = t;
    end = e;
  };
  const LocalRunOutcome r = RunLocalCase(o);
  ASSERT_EQ(r.end, RunEnd::kDone) << r.message;
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_DOUBLE_EQ(end, 0.3);
  EXPECT_EQ(r.step, last_step);

  const auto rows = MetricsFromResult(out);
  std::map<std::pair<std::string, std::string>, double> m;
  for (const auto& row : rows) {
    EXPECT_TRUE(row.run_id().empty());
    EXPECT_TRUE(m.emplace(std::make_pair(row.probe(), row.metric()), row.value()).second)
        << "duplicate " << row.probe() << "/" << row.metric();
  }
  store::H5Reader h(out);
  EXPECT_EQ(m.at({"", "steps"}), static_cast<double>(h.ReadIntAttribute("/", "steps")));
  EXPECT_EQ(m.at({"", "wall_time_s"}), h.ReadDoubleAttribute("/", "wall_time_s"));
  EXPECT_NEAR(m.at({"", "mass_balance_error"}), 0.0, 1e-12);
  const auto probes = h.ListGroup("/clusters");
  ASSERT_EQ(probes.size(), 10u);
  for (const auto& p : probes) {
    SCOPED_TRACE(p);
    EXPECT_EQ(m.at({p, "count"}),
              static_cast<double>(h.ReadIntAttribute("/clusters/" + p, "count")));
    for (const char* a : {"time_fraction", "frequency_hz", "mean_duration_s",
                          "mean_eps_s_in_cluster", "threshold"}) {
      EXPECT_EQ(m.at({p, a}), h.ReadDoubleAttribute("/clusters/" + p, a)) << a;
    }
    // The dominant and wavelet frequencies exist only where significant, in the file as in the
    // rows.
    const std::string sg = "/spectra/" + p, wg = "/wavelet/" + p;
    EXPECT_EQ(m.count({p, "dominant_hz"}), h.HasAttribute(sg, "dominant_hz") ? 1u : 0u);
    if (h.HasAttribute(sg, "dominant_hz")) {
      EXPECT_EQ(m.at({p, "dominant_hz"}), h.ReadDoubleAttribute(sg, "dominant_hz"));
    }
    EXPECT_EQ(m.count({p, "wavelet_cluster_hz"}),
              h.HasAttribute(wg, "cluster_frequency_hz") ? 1u : 0u);
    if (h.HasAttribute(wg, "cluster_frequency_hz")) {
      EXPECT_EQ(m.at({p, "wavelet_cluster_hz"}), h.ReadDoubleAttribute(wg, "cluster_frequency_hz"));
    }
    // The noise null model and the verdict.
    EXPECT_EQ(m.at({p, "noise_dominated"}),
              static_cast<double>(h.ReadIntAttribute("/clusters/" + p, "noise_dominated")));
    for (const char* a :
         {"null_time_fraction", "null_frequency_hz", "null_mean_duration_s", "dispersion_index"}) {
      EXPECT_EQ(m.at({p, a}), h.ReadDoubleAttribute("/clusters/" + p, a)) << a;
    }
    EXPECT_EQ(m.at({p, "mean_parcels"}), h.ReadDoubleAttribute("/probes/" + p, "mean_parcels"));
    const auto s = analysis::Summarize(h.ReadVector("/probes/" + p + "/eps_s"));
    EXPECT_EQ(m.at({p, "mean_eps_s"}), s.mean);
    EXPECT_EQ(m.at({p, "std_eps_s"}), s.stddev);
    // Soong's threshold is the signal's mean + 2 sigma: the two read-backs agree.
    EXPECT_NEAR(m.at({p, "threshold"}), s.mean + 2 * s.stddev, 1e-12);
  }
}

TEST(WorkerRemote, StopRequestCheckpointsAndTheRestartGivesTheSameBits) {
  const auto dir = TempDir("stop");
  const std::string a = (dir / "a.h5").string(), b = (dir / "b.h5").string();
  ASSERT_EQ(RunLocal(Small(a)), 0);
  std::atomic<bool> stop{false};
  LocalRunOptions first = Small(b);
  first.checkpoint_path = (dir / "b.ckpt.h5").string();
  first.stop_requested = &stop;
  first.on_step = [&](std::uint64_t step, double, double) {
    if (step == 640) stop = true;  // as a signal arriving during step 641 would
  };
  const LocalRunOutcome r = RunLocalCase(first);
  EXPECT_EQ(r.end, RunEnd::kCheckpointed);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.step, 640u);
  EXPECT_FALSE(std::filesystem::exists(b));
  ASSERT_TRUE(std::filesystem::exists(first.checkpoint_path));
  LocalRunOptions second;
  second.restart_path = first.checkpoint_path;
  second.out_path = b;
  second.progress = false;
  ASSERT_EQ(RunLocal(second), 0);
  EXPECT_EQ(Compare(a, b), 0);
}

TEST(WorkerRemote, AbortWritesNothingAndBadInputCarriesEveryMessage) {
  const auto dir = TempDir("abort");
  std::atomic<bool> abort{false};
  LocalRunOptions o = Small((dir / "run.h5").string());
  o.abort_requested = &abort;
  o.on_step = [&](std::uint64_t step, double, double) {
    if (step == 100) abort = true;
  };
  const LocalRunOutcome r = RunLocalCase(o);
  EXPECT_EQ(r.end, RunEnd::kAborted);
  EXPECT_EQ(r.step, 100u);
  EXPECT_FALSE(std::filesystem::exists(o.out_path));
  EXPECT_FALSE(std::filesystem::exists(o.out_path + ".partial"));

  LocalRunOptions bad = Small((dir / "bad.h5").string());
  bad.overrides.push_back("particles.diameter_m=-1");
  bad.overrides.push_back("particles.density_kg_m3=-1");
  const LocalRunOutcome b = RunLocalCase(bad);
  EXPECT_EQ(b.end, RunEnd::kBadInput);
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.message.find("particles.diameter_m"), std::string::npos) << b.message;
  EXPECT_NE(b.message.find("particles.density_kg_m3"), std::string::npos) << b.message;
}

// The worker refuses to send its token in plaintext to a server that is not on loopback (exit code
// 2, before any connection is made) unless told --insecure-plaintext; "127.example.com" is a name,
// not a loopback address.
TEST(WorkerRemote, TokenInPlaintextOffLoopbackIsRefused) {
  const auto dir = TempDir("plaintext");
  const std::string tokens = (dir / "worker.tokens").string();
  std::ofstream(tokens) << "worker-token-0123456789abcdef\n";
  for (const char* server : {"192.0.2.7:50051", "127.example.com:50051"}) {
    RemoteWorkerOptions o;
    o.server = server;
    o.token_file = tokens;
    o.work_dir = (dir / "work").string();
    o.once = true;
    std::atomic<bool> stop{false};
    EXPECT_EQ(RunRemoteWorker(o, stop), 2) << server;
  }
}

}  // namespace
}  // namespace riser::worker
