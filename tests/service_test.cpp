// riser-server in process on a loopback port picked by the OS, with real gRPC stubs: the whole
// client and worker protocol, auth, bad input, and load; and the `riser metrics` and `riser
// ensemble` tables against it.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "analysis/statistics.h"
#include "casespec/case_file.h"
#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "server/ensemble_plan.h"
#include "server/file_io.h"
#include "service_test_util.h"
#include "store/ensemble_h5.h"
#include "store/h5_file.h"
#include "store/run_ids.h"

namespace riser::server {
namespace {

namespace v1 = riser::v1;
using grpc::StatusCode;
using test_util::CaseText;
using test_util::Ctx;
using test_util::kClientToken;
using test_util::kWorkerToken;
using test_util::ServerFixture;

ServerOptions SmallLimits() {
  ServerOptions o;
  o.max_message_bytes = 256 << 10;
  o.max_result_bytes = 1 << 20;
  o.reaper_interval_ms = 50;
  return o;
}

class ServiceTest : public ::testing::Test {
 protected:
  explicit ServiceTest(ServerOptions o = SmallLimits()) : f_(o) {}

  v1::SubmitEnsembleResponse Submit(std::uint32_t seeds, const std::string& label = "t") {
    v1::SubmitEnsembleRequest req;
    req.set_case_textproto(CaseText("riser_demo"));
    req.set_seed_count(seeds);
    req.set_label(label);
    v1::SubmitEnsembleResponse resp;
    const auto st = f_.stub().SubmitEnsemble(Ctx(kClientToken).get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp;
  }

  v1::Lease Lease(const std::string& worker = "w1", std::uint32_t wait_ms = 0) {
    v1::LeaseRunRequest req;
    req.set_worker_id(worker);
    req.set_threads(1);
    req.set_wait_ms(wait_ms);
    v1::LeaseRunResponse resp;
    const auto st = f_.stub().LeaseRun(Ctx(kWorkerToken).get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    EXPECT_TRUE(resp.has_run());
    return resp.lease();
  }

  // Uploads `bytes` in chunks of `chunk` bytes with the given metrics.
  grpc::Status Upload(const v1::Lease& lease, const std::string& bytes,
                      const std::vector<std::tuple<std::string, std::string, double>>& metrics,
                      v1::UploadResultResponse* resp, std::size_t chunk = 64 << 10,
                      std::uint64_t declared = 0) {
    auto ctx = Ctx(kWorkerToken);
    auto writer = f_.stub().UploadResult(ctx.get(), resp);
    v1::UploadResultRequest h;
    h.mutable_header()->set_run_id(lease.run_id());
    h.mutable_header()->set_lease_token(lease.lease_token());
    h.mutable_header()->set_total_bytes(declared ? declared : bytes.size());
    h.mutable_header()->set_sha256(Sha256Hex(bytes));
    h.mutable_header()->set_wall_time_s(1.5);
    for (const auto& [probe, metric, value] : metrics) {
      auto* m = h.mutable_header()->add_metrics();
      m->set_probe(probe);
      m->set_metric(metric);
      m->set_value(value);
    }
    if (writer->Write(h)) {
      for (std::size_t off = 0; off < bytes.size(); off += chunk) {
        v1::UploadResultRequest d;
        d.set_data(bytes.substr(off, chunk));
        if (!writer->Write(d)) break;
      }
    }
    writer->WritesDone();
    return writer->Finish();
  }

  std::string Download(const v1::DownloadResultRequest& req, grpc::Status* st,
                       std::string* sha = nullptr) {
    auto ctx = Ctx(kClientToken);
    auto reader = f_.stub().DownloadResult(ctx.get(), req);
    std::string out;
    v1::FileChunk c;
    while (reader->Read(&c)) {
      EXPECT_EQ(c.offset(), out.size());
      out += c.data();
      if (sha) *sha = c.sha256();
    }
    *st = reader->Finish();
    return out;
  }

  std::string ResultFile(double level) {
    return test_util::WriteSmallResult(f_.tmp() + "/r" + std::to_string(level) + ".h5", level);
  }

  ServerFixture f_;
};

TEST_F(ServiceTest, SubmitLeaseHeartbeatUploadThenQueryStatsAndDownload) {
  const auto sub = Submit(2);
  ASSERT_EQ(sub.run_ids_size(), 2);
  EXPECT_EQ(sub.ensemble_id().rfind("ens-", 0), 0u);
  EXPECT_EQ(sub.case_sha256().size(), 64u);

  std::vector<std::string> files;
  const double levels[] = {1.0, 3.0};
  const double steps[] = {10.0, 14.0};
  for (int k = 0; k < 2; ++k) {
    const auto lease = Lease("w" + std::to_string(k));
    EXPECT_EQ(lease.run_id(), sub.run_ids(k));
    EXPECT_EQ(lease.heartbeat_interval_ms(), 10000u);  // a third of the 30 s lease
    EXPECT_NE(lease.case_textproto().find("seed: " + std::to_string(lease.seed())),
              std::string::npos);
    v1::HeartbeatRequest hb;
    hb.set_run_id(lease.run_id());
    hb.set_lease_token(lease.lease_token());
    hb.mutable_progress()->set_step(7);
    hb.mutable_progress()->set_sim_time_s(0.25);
    v1::HeartbeatResponse hbr;
    ASSERT_TRUE(f_.stub().Heartbeat(Ctx(kWorkerToken).get(), hb, &hbr).ok());
    EXPECT_FALSE(hbr.cancel());
    v1::Run run;
    v1::GetRunRequest gr;
    gr.set_run_id(lease.run_id());
    ASSERT_TRUE(f_.stub().GetRun(Ctx(kClientToken).get(), gr, &run).ok());
    EXPECT_EQ(run.state(), v1::RUNNING);
    EXPECT_EQ(run.progress().step(), 7u);

    files.push_back(ResultFile(levels[k]));
    v1::UploadResultResponse up;
    const auto st =
        Upload(lease, files.back(),
               {{"wall_y10", "frequency_hz", 2.0 + k}, {"", "steps", steps[k]}}, &up, 5000);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_FALSE(up.duplicate());
    EXPECT_EQ(up.run().state(), v1::SUCCEEDED);
    EXPECT_EQ(up.run().result_bytes(), files.back().size());
  }

  v1::QueryMetricsRequest q;
  q.set_ensemble_id(sub.ensemble_id());
  q.set_metric("frequency_hz");
  v1::QueryMetricsResponse rows;
  ASSERT_TRUE(f_.stub().QueryMetrics(Ctx(kClientToken).get(), q, &rows).ok());
  ASSERT_EQ(rows.rows_size(), 2);
  EXPECT_EQ(rows.rows(0).probe(), "wall_y10");
  EXPECT_DOUBLE_EQ(rows.rows(0).value(), 2.0);
  EXPECT_EQ(rows.rows(0).run_id(), sub.run_ids(0));

  v1::GetEnsembleStatsRequest sr;
  sr.set_ensemble_id(sub.ensemble_id());
  sr.set_metric("steps");
  v1::EnsembleStats stats;
  ASSERT_TRUE(f_.stub().GetEnsembleStats(Ctx(kClientToken).get(), sr, &stats).ok());
  ASSERT_EQ(stats.stats_size(), 1);
  // steps 10 and 14: mean 12, s = sqrt(8) = 2.8284271, half-width = t(0.975, 1) s / sqrt(2) =
  // 12.706205 * 2 = 25.41241.
  EXPECT_EQ(stats.stats(0).n(), 2u);
  EXPECT_DOUBLE_EQ(stats.stats(0).mean(), 12.0);
  EXPECT_NEAR(stats.stats(0).stddev(), std::sqrt(8.0), 1e-12);
  EXPECT_NEAR(stats.stats(0).ci95_high(), 12.0 + 25.41241, 1e-4);
  EXPECT_TRUE(stats.ensemble().done());
  EXPECT_TRUE(stats.ensemble().has_average());
  EXPECT_EQ(stats.ensemble().succeeded(), 2u);

  // The run's result comes back byte for byte.
  v1::DownloadResultRequest dr;
  dr.set_run_id(sub.run_ids(1));
  grpc::Status st;
  std::string sha;
  EXPECT_EQ(Download(dr, &st, &sha), files[1]);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(sha, Sha256Hex(files[1]));

  // The ensemble average: cell i holds level + i, so the mean over levels 1 and 3 is 2 + i, the
  // standard deviation sqrt(2), and the band 2 + i -+ 12.706205.
  v1::DownloadResultRequest de;
  de.set_ensemble_id(sub.ensemble_id());
  const std::string avg = Download(de, &st);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const std::string path = f_.tmp() + "/avg.h5";
  std::ofstream(path, std::ios::binary) << avg;
  store::H5Reader r(path);
  EXPECT_EQ(r.ReadIntAttribute("/", "n"), 2);
  EXPECT_EQ(r.ReadStringAttribute("/", "run_ids"), sub.run_ids(0) + "," + sub.run_ids(1));
  EXPECT_EQ(r.ReadStringAttribute("/", "case_sha256"), sub.case_sha256());
  EXPECT_EQ(r.ReadVector("/grid/x").size(), 4u);
  EXPECT_EQ(r.Shape("/mean/ug_y"), (std::vector<hsize_t>{3, 4}));
  const auto mean = r.ReadVector("/mean/eps_s");
  const auto sd = r.ReadVector("/std/vp_x");
  const auto lo = r.ReadVector("/ci95_low/ug_x");
  for (int i = 0; i < 12; ++i) {
    EXPECT_DOUBLE_EQ(mean[i], 2.0 + i);
    EXPECT_NEAR(sd[i], std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(lo[i], 2.0 + i - 12.706205, 1e-5);
  }
}

TEST_F(ServiceTest, TokensAreCheckedAndRolesEnforced) {
  v1::SubmitEnsembleRequest sub;
  sub.set_case_textproto(CaseText("riser_demo"));
  v1::SubmitEnsembleResponse sresp;
  EXPECT_EQ(f_.stub().SubmitEnsemble(Ctx("").get(), sub, &sresp).error_code(),
            StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(
      f_.stub().SubmitEnsemble(Ctx("not-a-token-of-this-server").get(), sub, &sresp).error_code(),
      StatusCode::UNAUTHENTICATED);
  const auto denied = f_.stub().SubmitEnsemble(Ctx(kWorkerToken).get(), sub, &sresp);
  EXPECT_EQ(denied.error_code(), StatusCode::PERMISSION_DENIED);
  EXPECT_NE(denied.error_message().find("client token"), std::string::npos);
  {
    auto ctx = Ctx("");
    ctx->AddMetadata("authorization", "Basic " + kClientToken);
    EXPECT_EQ(f_.stub().SubmitEnsemble(ctx.get(), sub, &sresp).error_code(),
              StatusCode::UNAUTHENTICATED);
  }
  v1::LeaseRunRequest lr;
  lr.set_worker_id("w");
  v1::LeaseRunResponse lresp;
  EXPECT_EQ(f_.stub().LeaseRun(Ctx(kClientToken).get(), lr, &lresp).error_code(),
            StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(f_.stub().LeaseRun(Ctx("").get(), lr, &lresp).error_code(),
            StatusCode::UNAUTHENTICATED);
  v1::QueryMetricsRequest q;
  v1::QueryMetricsResponse qr;
  EXPECT_EQ(f_.stub().QueryMetrics(Ctx(kWorkerToken).get(), q, &qr).error_code(),
            StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(f_.stub().QueryMetrics(Ctx(kClientToken).get(), q, &qr).ok());
  // Refusals happen before anything is queued.
  v1::ListRunsRequest l;
  v1::ListRunsResponse runs;
  ASSERT_TRUE(f_.stub().ListRuns(Ctx(kClientToken).get(), l, &runs).ok());
  EXPECT_EQ(runs.runs_size(), 0);
}

TEST_F(ServiceTest, InvalidCaseListsEveryViolationPerSweepPointAndQueuesNothing) {
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  req.add_overrides("particles.restitution=2");
  auto* ax = req.add_sweep();
  ax->set_path("particles.diameter_m");
  ax->add_values("0.0002");
  ax->add_values("-0.0001");
  req.set_seed_count(2);
  v1::SubmitEnsembleResponse resp;
  const auto st = f_.stub().SubmitEnsemble(Ctx(kClientToken).get(), req, &resp);
  ASSERT_EQ(st.error_code(), StatusCode::INVALID_ARGUMENT);
  const std::string& m = st.error_message();
  EXPECT_NE(m.find("nothing queued"), std::string::npos) << m;
  // The restitution violation at both sweep points, the diameter one at point 1 only.
  EXPECT_NE(m.find("sweep point 0 (particles.diameter_m=0.0002): particles.restitution = 2"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("sweep point 1 (particles.diameter_m=-0.0001): particles.restitution = 2"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("sweep point 1 (particles.diameter_m=-0.0001): particles.diameter_m = "
                   "-0.0001: must be > 0"),
            std::string::npos)
      << m;
  v1::ValidateCaseResponse details;
  ASSERT_TRUE(details.ParseFromString(st.error_details()));
  EXPECT_GE(details.violations_size(), 3);

  v1::SubmitEnsembleRequest bad;
  bad.set_case_textproto(CaseText("riser_demo"));
  bad.set_seed_count(0);
  bad.set_max_attempts(50);
  bad.add_sweep()->set_path("grid.nx");
  const auto st2 = f_.stub().SubmitEnsemble(Ctx(kClientToken).get(), bad, &resp);
  EXPECT_EQ(st2.error_code(), StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st2.error_message().find("seed_count = 0: must be >= 1"), std::string::npos);
  EXPECT_NE(st2.error_message().find("max_attempts = 50: must be at most 20"), std::string::npos);
  EXPECT_NE(st2.error_message().find("sweep[0] (grid.nx): must have at least one value"),
            std::string::npos);

  v1::ListRunsRequest l;
  v1::ListRunsResponse runs;
  ASSERT_TRUE(f_.stub().ListRuns(Ctx(kClientToken).get(), l, &runs).ok());
  EXPECT_EQ(runs.runs_size(), 0);
}

TEST_F(ServiceTest, OversizedMessagesAndFilesAreResourceExhausted) {
  v1::ValidateCaseRequest req;
  req.set_case_textproto(std::string(512 << 10, '#'));  // larger than the 256 KiB limit
  v1::ValidateCaseResponse resp;
  EXPECT_EQ(f_.stub().ValidateCase(Ctx(kClientToken).get(), req, &resp).error_code(),
            StatusCode::RESOURCE_EXHAUSTED);
  Submit(1);
  const auto lease = Lease();
  v1::UploadResultResponse up;
  const auto st = Upload(lease, "tiny", {}, &up, 4, /*declared=*/2 << 20);
  EXPECT_EQ(st.error_code(), StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(st.error_message().find("--max-result-bytes"), std::string::npos);
  // A chunk over the message limit is refused by gRPC itself.
  const std::string big = ResultFile(0.0) + std::string(300 << 10, 'x');
  EXPECT_EQ(Upload(lease, big, {}, &up, big.size()).error_code(), StatusCode::RESOURCE_EXHAUSTED);
}

TEST_F(ServiceTest, UnknownIdsAreNotFoundNamingTheId) {
  v1::GetRunRequest gr;
  gr.set_run_id("run-987654");
  v1::Run run;
  auto st = f_.stub().GetRun(Ctx(kClientToken).get(), gr, &run);
  EXPECT_EQ(st.error_code(), StatusCode::NOT_FOUND);
  EXPECT_NE(st.error_message().find("run-987654"), std::string::npos);
  v1::GetEnsembleRequest ge;
  ge.set_ensemble_id("ens-55");
  v1::Ensemble e;
  st = f_.stub().GetEnsemble(Ctx(kClientToken).get(), ge, &e);
  EXPECT_EQ(st.error_code(), StatusCode::NOT_FOUND);
  EXPECT_NE(st.error_message().find("ens-55"), std::string::npos);
  v1::QueryMetricsRequest q;
  q.set_ensemble_id("ens-55");
  v1::QueryMetricsResponse qr;
  EXPECT_EQ(f_.stub().QueryMetrics(Ctx(kClientToken).get(), q, &qr).error_code(),
            StatusCode::NOT_FOUND);
  v1::HeartbeatRequest hb;
  hb.set_run_id("run-3");
  v1::HeartbeatResponse hbr;
  st = f_.stub().Heartbeat(Ctx(kWorkerToken).get(), hb, &hbr);
  EXPECT_EQ(st.error_code(), StatusCode::NOT_FOUND);
  EXPECT_NE(st.error_message().find("run-3"), std::string::npos);
  gr.set_run_id("ens-1");
  st = f_.stub().GetRun(Ctx(kClientToken).get(), gr, &run);
  EXPECT_EQ(st.error_code(), StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("run_id = 'ens-1': must be run-<n>"), std::string::npos);
}

TEST_F(ServiceTest, LostLeaseUploadIsRefusedAndRepeatedUploadIsADuplicate) {
  Submit(1);
  const auto a = Lease("wa");
  v1::CancelRunRequest cr;
  cr.set_run_id(a.run_id());
  v1::Run run;
  // The first holder's lease is lost through cancellation: told by its heartbeat, refused upload.
  ASSERT_TRUE(f_.stub().CancelRun(Ctx(kClientToken).get(), cr, &run).ok());
  EXPECT_EQ(run.state(), v1::CANCELLED);
  v1::HeartbeatRequest hb;
  hb.set_run_id(a.run_id());
  hb.set_lease_token(a.lease_token());
  v1::HeartbeatResponse hbr;
  ASSERT_TRUE(f_.stub().Heartbeat(Ctx(kWorkerToken).get(), hb, &hbr).ok());
  EXPECT_TRUE(hbr.cancel());
  v1::UploadResultResponse up;
  const std::string file = ResultFile(1.0);
  auto st = Upload(a, file, {}, &up);
  EXPECT_EQ(st.error_code(), StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(st.error_message().find("lease lost"), std::string::npos) << st.error_message();
  EXPECT_EQ(f_.stub().CancelRun(Ctx(kClientToken).get(), cr, &run).error_code(),
            StatusCode::FAILED_PRECONDITION);

  Submit(1);
  const auto b = Lease("wb");
  ASSERT_TRUE(Upload(b, file, {{"p", "m", 1}}, &up).ok());
  EXPECT_FALSE(up.duplicate());
  st = Upload(b, file, {{"p", "m", 1}}, &up);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(up.duplicate());
  EXPECT_EQ(up.run().state(), v1::SUCCEEDED);
  // A corrupted transfer (hash mismatch) is refused; the stored result is untouched.
  Submit(1);
  const auto c = Lease("wc");
  auto ctx = Ctx(kWorkerToken);
  auto writer = f_.stub().UploadResult(ctx.get(), &up);
  v1::UploadResultRequest h;
  h.mutable_header()->set_run_id(c.run_id());
  h.mutable_header()->set_lease_token(c.lease_token());
  h.mutable_header()->set_total_bytes(file.size());
  h.mutable_header()->set_sha256(Sha256Hex("something else"));
  writer->Write(h);
  v1::UploadResultRequest d;
  d.set_data(file);
  writer->Write(d);
  writer->WritesDone();
  EXPECT_EQ(writer->Finish().error_code(), StatusCode::DATA_LOSS);
}

TEST(ServiceExpiry, ExpiredLeaseGoesBackToTheQueueAndItsUploadIsRefused) {
  ServerOptions o = SmallLimits();
  o.lease_seconds = 1;
  ServerFixture f(o);
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  v1::SubmitEnsembleResponse sub;
  ASSERT_TRUE(f.stub().SubmitEnsemble(Ctx(kClientToken).get(), req, &sub).ok());
  v1::LeaseRunRequest lr;
  lr.set_worker_id("dead-worker");
  v1::LeaseRunResponse first;
  ASSERT_TRUE(f.stub().LeaseRun(Ctx(kWorkerToken).get(), lr, &first).ok());
  ASSERT_TRUE(first.has_run());
  // The reaper (every 50 ms here) requeues the run once the 1 s lease expires; the long poll of
  // the second worker picks it up.
  lr.set_worker_id("live-worker");
  lr.set_wait_ms(5000);
  v1::LeaseRunResponse second;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(f.stub().LeaseRun(Ctx(kWorkerToken).get(), lr, &second).ok());
  ASSERT_TRUE(second.has_run());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  EXPECT_EQ(second.lease().run_id(), first.lease().run_id());
  EXPECT_EQ(second.lease().attempt(), 2u);
  v1::UploadResultResponse up;
  auto ctx = Ctx(kWorkerToken);
  auto writer = f.stub().UploadResult(ctx.get(), &up);
  v1::UploadResultRequest h;
  h.mutable_header()->set_run_id(first.lease().run_id());
  h.mutable_header()->set_lease_token(first.lease().lease_token());
  h.mutable_header()->set_total_bytes(3);
  h.mutable_header()->set_sha256(Sha256Hex("abc"));
  writer->Write(h);
  writer->WritesDone();
  const auto st = writer->Finish();
  EXPECT_EQ(st.error_code(), StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(st.error_message().find("lease lost"), std::string::npos);
  v1::GetRunRequest gr;
  gr.set_run_id(first.lease().run_id());
  v1::Run run;
  ASSERT_TRUE(f.stub().GetRun(Ctx(kClientToken).get(), gr, &run).ok());
  ASSERT_EQ(run.attempts_size(), 2);
  EXPECT_EQ(run.attempts(0).outcome(), "lease expired");
  EXPECT_EQ(run.attempts(0).worker_id(), "dead-worker");
}

TEST_F(ServiceTest, LongPollWaitsForASubmissionOrTimesOut) {
  v1::LeaseRunRequest lr;
  lr.set_worker_id("w");
  lr.set_wait_ms(300);
  v1::LeaseRunResponse resp;
  auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(f_.stub().LeaseRun(Ctx(kWorkerToken).get(), lr, &resp).ok());
  EXPECT_FALSE(resp.has_run());
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(290));

  lr.set_wait_ms(10000);
  t0 = std::chrono::steady_clock::now();
  std::thread submit([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    Submit(1);
  });
  ASSERT_TRUE(f_.stub().LeaseRun(Ctx(kWorkerToken).get(), lr, &resp).ok());
  submit.join();
  EXPECT_TRUE(resp.has_run());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
}

TEST_F(ServiceTest, WatchRunStreamsChangesUntilTheTerminalState) {
  const auto sub = Submit(1);
  std::vector<v1::Run> seen;
  std::mutex mu;
  grpc::Status watch_status;
  std::thread watcher([&] {
    v1::WatchRunRequest w;
    w.set_run_id(sub.run_ids(0));
    w.set_min_interval_ms(20);
    auto ctx = Ctx(kClientToken);
    auto reader = f_.stub().WatchRun(ctx.get(), w);
    v1::Run r;
    while (reader->Read(&r)) {
      std::lock_guard<std::mutex> lock(mu);
      seen.push_back(r);
    }
    watch_status = reader->Finish();
  });
  auto wait_for = [&](v1::RunState s) {
    for (int i = 0; i < 200; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!seen.empty() && seen.back().state() == s) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  };
  EXPECT_TRUE(wait_for(v1::QUEUED));
  const auto lease = Lease();
  EXPECT_TRUE(wait_for(v1::LEASED));
  v1::HeartbeatRequest hb;
  hb.set_run_id(lease.run_id());
  hb.set_lease_token(lease.lease_token());
  hb.mutable_progress()->set_step(3);
  v1::HeartbeatResponse hbr;
  ASSERT_TRUE(f_.stub().Heartbeat(Ctx(kWorkerToken).get(), hb, &hbr).ok());
  EXPECT_TRUE(wait_for(v1::RUNNING));
  v1::UploadResultResponse up;
  ASSERT_TRUE(Upload(lease, ResultFile(2.0), {}, &up).ok());
  watcher.join();
  EXPECT_TRUE(watch_status.ok()) << watch_status.error_message();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().state(), v1::SUCCEEDED);

  // A client that goes away ends its watch (the server notices the cancellation).
  const auto sub2 = Submit(1);
  v1::WatchRunRequest w;
  w.set_run_id(sub2.run_ids(0));
  auto ctx = Ctx(kClientToken);
  auto reader = f_.stub().WatchRun(ctx.get(), w);
  v1::Run r;
  ASSERT_TRUE(reader->Read(&r));
  ctx->TryCancel();
  while (reader->Read(&r)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), StatusCode::CANCELLED);
}

TEST_F(ServiceTest, FailReleaseAndCheckpointDownload) {
  const auto sub = Submit(2);
  const auto a = Lease("w1");
  v1::FailRunRequest fr;
  fr.set_run_id(a.run_id());
  fr.set_lease_token(a.lease_token());
  fr.set_reason("diverged: gas velocity not finite at step 12, t = 0.001 s");
  fr.set_retryable(false);
  v1::Run run;
  ASSERT_TRUE(f_.stub().FailRun(Ctx(kWorkerToken).get(), fr, &run).ok());
  EXPECT_EQ(run.state(), v1::FAILED);
  EXPECT_NE(run.error().find("diverged"), std::string::npos);

  const auto b = Lease("w2");
  const std::string checkpoint(300000, 'c');  // several chunks at the 256 KiB message limit
  {
    auto ctx = Ctx(kWorkerToken);
    auto writer = f_.stub().ReleaseRun(ctx.get(), &run);
    v1::ReleaseRunRequest h;
    h.mutable_header()->set_run_id(b.run_id());
    h.mutable_header()->set_lease_token(b.lease_token());
    h.mutable_header()->set_checkpoint_bytes(checkpoint.size());
    h.mutable_header()->set_checkpoint_sha256(Sha256Hex(checkpoint));
    h.mutable_header()->mutable_progress()->set_step(40);
    ASSERT_TRUE(writer->Write(h));
    for (std::size_t off = 0; off < checkpoint.size(); off += 100000) {
      v1::ReleaseRunRequest d;
      d.set_data(checkpoint.substr(off, 100000));
      ASSERT_TRUE(writer->Write(d));
    }
    writer->WritesDone();
    const auto st = writer->Finish();
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  EXPECT_EQ(run.state(), v1::QUEUED);
  EXPECT_EQ(run.attempts_used(), 0u);
  EXPECT_EQ(run.attempts(0).outcome(), "released");

  const auto c = Lease("w3");
  EXPECT_EQ(c.run_id(), b.run_id());
  EXPECT_TRUE(c.has_checkpoint());
  v1::DownloadCheckpointRequest dc;
  dc.set_run_id(c.run_id());
  dc.set_lease_token(c.lease_token());
  auto ctx = Ctx(kWorkerToken);
  auto reader = f_.stub().DownloadCheckpoint(ctx.get(), dc);
  std::string got;
  v1::FileChunk chunk;
  int chunks = 0;
  while (reader->Read(&chunk)) {
    got += chunk.data();
    ++chunks;
    EXPECT_EQ(chunk.total_bytes(), checkpoint.size());
    EXPECT_EQ(chunk.sha256(), Sha256Hex(checkpoint));
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(got, checkpoint);
  EXPECT_GE(chunks, 2);
  // The old lease's token no longer fetches it.
  dc.set_lease_token(b.lease_token());
  auto ctx2 = Ctx(kWorkerToken);
  auto reader2 = f_.stub().DownloadCheckpoint(ctx2.get(), dc);
  while (reader2->Read(&chunk)) {
  }
  EXPECT_EQ(reader2->Finish().error_code(), StatusCode::FAILED_PRECONDITION);
  (void)sub;
}

// Random bytes as SubmitEnsemble requests for a bounded time: every call gets a status, none
// crashes the server, and it still answers afterwards.
TEST_F(ServiceTest, RandomBytesToSubmitEnsembleDoNotCrashTheServer) {
  grpc::GenericStub generic(f_.channel());
  std::mt19937_64 rng(12345);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  int calls = 0, ok = 0;
  // The server's protobuf parser logs every invalid UTF-8 string; keep the test output readable.
  google::protobuf::LogSilencer quiet;
  static constexpr char kText[] = "name: \"x\" grid { nx: 4 ny: -1 } gas {} seed: 7 }{[]:.=-e9\n";
  while (std::chrono::steady_clock::now() < end && calls < 20000) {
    std::string payload(rng() % 512, '\0');
    for (auto& ch : payload) ch = static_cast<char>(rng());
    // Half the payloads are a well-formed field 2 (case_textproto) holding random case-like
    // text, to get past the wire format into the text parser and the validator.
    if (calls % 2 && payload.size() > 2) {
      payload[0] = 0x12;
      payload[1] = static_cast<char>(payload.size() - 2 > 127 ? 127 : payload.size() - 2);
      for (std::size_t i = 2; i < payload.size(); ++i) {
        payload[i] = kText[rng() % (sizeof kText - 1)];
      }
    }
    grpc::Slice slice(payload);
    grpc::ByteBuffer request(&slice, 1), reply;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", rpc::BearerValue(kClientToken));
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    const grpc::Status status = test_util::GenericUnaryCall(
        generic, &ctx, "/riser.v1.Riser/SubmitEnsemble", &request, &reply);
    EXPECT_NE(status.error_code(), StatusCode::UNAVAILABLE) << "server gone after " << calls;
    if (status.ok()) ++ok;
    ++calls;
  }
  EXPECT_GT(calls, 100);
  v1::ValidateCaseRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  v1::ValidateCaseResponse resp;
  EXPECT_TRUE(f_.stub().ValidateCase(Ctx(kClientToken).get(), req, &resp).ok());
  EXPECT_TRUE(resp.valid());
}

// 50 client threads query metrics and statistics while two workers lease and upload 16 runs:
// every call succeeds (no SQLITE_BUSY or anything else reaches a client).
TEST_F(ServiceTest, FiftyConcurrentClientsWhileWorkersUpload) {
  const auto sub = Submit(16);
  const std::string file = ResultFile(1.0);
  std::atomic<bool> done{false};
  std::atomic<int> errors{0}, queries{0};
  std::mutex err_mu;
  std::string first_error;
  auto record = [&](const grpc::Status& st) {
    if (st.ok()) return;
    ++errors;
    std::lock_guard<std::mutex> lock(err_mu);
    if (first_error.empty()) first_error = st.error_message();
  };
  std::vector<std::thread> clients;
  for (int t = 0; t < 50; ++t) {
    clients.emplace_back([&, t] {
      auto stub = v1::Riser::NewStub(f_.channel());
      while (!done) {
        if (t % 2) {
          v1::QueryMetricsRequest q;
          q.set_ensemble_id(sub.ensemble_id());
          q.set_probe("p" + std::to_string(t % 5));
          v1::QueryMetricsResponse r;
          record(stub->QueryMetrics(Ctx(kClientToken).get(), q, &r));
        } else {
          v1::GetEnsembleStatsRequest q;
          q.set_ensemble_id(sub.ensemble_id());
          v1::EnsembleStats r;
          record(stub->GetEnsembleStats(Ctx(kClientToken).get(), q, &r));
        }
        ++queries;
      }
    });
  }
  std::vector<std::thread> workers;
  std::atomic<int> uploaded{0};
  for (int w = 0; w < 2; ++w) {
    workers.emplace_back([&, w] {
      while (true) {
        v1::LeaseRunRequest lr;
        lr.set_worker_id("w" + std::to_string(w));
        v1::LeaseRunResponse resp;
        const auto st = f_.stub().LeaseRun(Ctx(kWorkerToken).get(), lr, &resp);
        record(st);
        if (!st.ok() || !resp.has_run()) return;
        std::vector<std::tuple<std::string, std::string, double>> metrics;
        for (int p = 0; p < 5; ++p) {
          for (int m = 0; m < 5; ++m) {
            metrics.emplace_back(std::string("p").append(std::to_string(p)),
                                 std::string("m").append(std::to_string(m)), p * 10.0 + m);
          }
        }
        v1::UploadResultResponse up;
        record(Upload(resp.lease(), file, metrics, &up));
        ++uploaded;
      }
    });
  }
  for (auto& w : workers) w.join();
  done = true;
  for (auto& c : clients) c.join();
  EXPECT_EQ(errors.load(), 0) << first_error;
  EXPECT_EQ(uploaded.load(), 16);
  EXPECT_GT(queries.load(), 50);
  v1::GetEnsembleRequest ge;
  ge.set_ensemble_id(sub.ensemble_id());
  v1::Ensemble e;
  ASSERT_TRUE(f_.stub().GetEnsemble(Ctx(kClientToken).get(), ge, &e).ok());
  EXPECT_EQ(e.succeeded(), 16u);
}

// The ensemble average is derived data: lost (a crash between the run's commit and the file's
// rename, or deleted), it is rewritten when the server starts.
TEST(ServiceRestart, MissingEnsembleAverageIsRewrittenOnStartup) {
  test_util::TempDir dir;
  ServerOptions o = SmallLimits();
  o.listen = "127.0.0.1:0";
  o.data_dir = dir.path() + "/data";
  o.client_tokens = {kClientToken};
  o.worker_tokens = {kWorkerToken};
  std::string average;
  {
    RiserServer s(o);
    auto& db = s.db();
    v1::SubmitEnsembleRequest req;
    req.set_case_textproto(CaseText("riser_demo"));
    store::NewEnsemble plan;
    ASSERT_TRUE(PlanEnsemble(req, &plan).ok());
    const auto sub = db.Submit(plan);
    const auto l = db.Lease("w", 1, 30000);
    const std::string run_dir = o.data_dir + "/runs/run-" + std::to_string(l->run_id);
    std::filesystem::create_directories(run_dir);
    const std::string bytes = test_util::WriteSmallResult(run_dir + "/up.part", 5.0);
    db.CompleteUpload(
        l->run_id, l->lease_token,
        {run_dir + "/up.part", run_dir + "/result.h5", bytes.size(), Sha256Hex(bytes)},
        {{"", "steps", 1}});
    average = store::EnsembleAveragePath(o.data_dir, sub.ensemble_id, 0);
  }
  // Committed, but as if the server had crashed before writing the average.
  std::filesystem::remove(average);
  RiserServer restarted(o);
  for (int i = 0; i < 200 && !std::filesystem::exists(average); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(std::filesystem::exists(average));
  restarted.Shutdown();
  store::H5Reader r(average);
  EXPECT_EQ(r.ReadIntAttribute("/", "n"), 1);
  EXPECT_DOUBLE_EQ(r.ReadVector("/mean/eps_s")[3], 8.0);
}

TEST(ServiceConfig, RefusesToStartWithoutAuthUnlessLoopbackAndAskedFor) {
  test_util::TempDir dir;
  ServerOptions o;
  o.data_dir = dir.path();
  o.listen = "127.0.0.1:0";
  try {
    RiserServer s(o);
    FAIL() << "a server without tokens must not start without --insecure-no-auth";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--insecure-no-auth"), std::string::npos);
  }
  o.insecure_no_auth = true;
  o.listen = "0.0.0.0:0";
  EXPECT_THROW(RiserServer s(o), std::runtime_error);
  o.listen = "127.0.0.1:0";
  RiserServer s(o);
  auto stub = v1::Riser::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(s.port()),
                                                     grpc::InsecureChannelCredentials()));
  v1::ListRunsRequest l;
  v1::ListRunsResponse r;
  EXPECT_TRUE(stub->ListRuns(Ctx("").get(), l, &r).ok());
  EXPECT_TRUE(IsLoopbackAddress("[::1]:5"));
  EXPECT_TRUE(IsLoopbackAddress("localhost:50051"));
  EXPECT_FALSE(IsLoopbackAddress("10.0.0.1:50051"));
  EXPECT_FALSE(IsLoopbackAddress("[::]:50051"));
}

// The riser demo with a description of `description_bytes` and `padding_bytes` of comment lines
// (which the canonical text drops).
std::string BigCase(std::size_t description_bytes, std::size_t padding_bytes) {
  std::string text = CaseText("riser_demo");
  const auto at = text.find("description: ");
  text.erase(at, text.find('\n', at) - at);
  text.insert(at, "description: \"" + std::string(description_bytes, 'd') + "\"");
  for (std::size_t n = 0; n < padding_bytes; n += 100) text += "#" + std::string(98, 'c') + "\n";
  return text;
}

// The file's size, 0 when it does not exist.
std::uintmax_t SizeOf(const std::string& path) {
  std::error_code ec;
  const auto n = std::filesystem::file_size(path, ec);
  return ec ? 0 : n;
}

// AddressSanitizer keeps freed memory in quarantine (up to 256 MB), so the peak RSS of a sanitized
// build says nothing about what the code holds: the RSS bounds are checked in the other builds.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Resets the peak resident set to the current one (Linux: "5" to /proc/self/clear_refs), so a
// test measures its own peak whatever ran before it in the process.
void ResetPeakRss() { std::ofstream("/proc/self/clear_refs") << "5"; }

// The peak resident set of this process (VmHWM), kB.
long PeakRssKb() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

// A 200 KB case (a 64 KiB description, the most allowed, and comments) x 500 seeds stores its
// case text once: the runs keep their seeds and hashes, and the text a worker leases is rebuilt.
TEST(ServiceBounds, BigSubmissionStoresTheCaseTextOnce) {
  ServerFixture f;  // the default 16 MiB message limit
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(BigCase(64 << 10, 136 << 10));
  ASSERT_GE(req.case_textproto().size(), 200000u);
  req.set_seed_count(500);
  ResetPeakRss();
  const long rss_before = PeakRssKb();
  v1::SubmitEnsembleResponse resp;
  const auto st = f.stub().SubmitEnsemble(Ctx(kClientToken, 120).get(), req, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(resp.run_ids_size(), 500);
  const long rss_growth_kb = PeakRssKb() - rss_before;
  const std::string db = f.tmp() + "/data/riser.db";
  const std::uintmax_t bytes = SizeOf(db) + SizeOf(db + "-wal");
  v1::ValidateCaseRequest vreq;
  vreq.set_case_textproto(req.case_textproto());
  v1::ValidateCaseResponse vresp;
  ASSERT_TRUE(f.stub().ValidateCase(Ctx(kClientToken).get(), vreq, &vresp).ok());
  const std::size_t canonical = casespec::CanonicalText(vresp.resolved_case()).size();
  // One copy of the ~68 KB canonical text in the cases table, another in the WAL until it is
  // checkpointed, and per run a row of the runs table (ids, seed, 64-hex hash, defaults) and its
  // index entries, well under 1 KiB: at most 4 canonical copies + 500 KiB. One copy per run, as
  // before, would be 500 x 68 KB = 34 MB.
  const std::uintmax_t bound = 4 * canonical + 500 * 1024;
  std::cout << "riser.db + wal after 500 runs of a " << req.case_textproto().size()
            << "-byte case: " << bytes << " bytes (bound " << bound << "); peak RSS growth "
            << rss_growth_kb << " kB\n";
  EXPECT_LT(bytes, bound);
  if (!kSanitized) {
    EXPECT_LT(rss_growth_kb, 64 * 1024);  // before: +125 MB for this submission
  }

  v1::LeaseRunRequest lreq;
  lreq.set_worker_id("w1");
  v1::LeaseRunResponse lease;
  ASSERT_TRUE(f.stub().LeaseRun(Ctx(kWorkerToken).get(), lreq, &lease).ok());
  ASSERT_TRUE(lease.has_run());
  EXPECT_EQ(lease.lease().run_id(), resp.run_ids(0));
  const std::string& text = lease.lease().case_textproto();
  EXPECT_NE(text.find(std::string(64 << 10, 'd')), std::string::npos);
  EXPECT_NE(text.find("seed: " + std::to_string(lease.lease().seed())), std::string::npos);
  v1::GetRunRequest g;
  g.set_run_id(resp.run_ids(0));
  v1::Run run;
  ASSERT_TRUE(f.stub().GetRun(Ctx(kClientToken).get(), g, &run).ok());
  EXPECT_EQ(Sha256Hex(text), run.case_sha256());
}

// Every bound of a submission: INVALID_ARGUMENT naming the field, the value and the limit.
TEST(ServiceBounds, OversizedSubmissionsAreRefusedWithTheLimit) {
  ServerFixture f;
  const auto refused = [&](v1::SubmitEnsembleRequest req, std::vector<std::string> parts) {
    v1::SubmitEnsembleResponse resp;
    const auto st = f.stub().SubmitEnsemble(Ctx(kClientToken, 60).get(), req, &resp);
    EXPECT_EQ(st.error_code(), StatusCode::INVALID_ARGUMENT) << parts[0];
    for (const auto& p : parts)
      EXPECT_NE(st.error_message().find(p), std::string::npos) << st.error_message().substr(0, 400);
  };
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(BigCase(100, (256 << 10) + 1));
  refused(req, {"case_textproto: " + std::to_string(req.case_textproto().size()) + " bytes",
                "at most 262144"});
  req.set_case_textproto(BigCase((64 << 10) + 1, 0));
  refused(req, {"case.description: 65537 bytes", "at most 65536"});
  std::string probes = CaseText("riser_demo");
  for (int k = 0; k < 65; ++k) {
    probes += "probes { name: \"extra" + std::to_string(k) + "\" x_m: 0.04 y_m: 0.5 }\n";
  }
  req.set_case_textproto(probes);
  refused(req, {"case.probes: 75 probes", "at most 64"});
  req.set_case_textproto(CaseText("riser_demo"));
  req.set_seed_count(10001);
  refused(req, {"seed_count = 10001", "at most 10000"});
  req.set_seed_count(5000);  // 5000 runs x ~68 KB = 340 MB of resolved text
  req.set_case_textproto(BigCase(64 << 10, 0));
  refused(req, {"5000 runs x", "at most 268435456"});
  req.set_seed_count(1);
  req.set_label(std::string(1025, 'l'));
  refused(req, {"label: 1025 bytes", "at most 1024"});
  v1::ValidateCaseRequest v;  // the case bounds hold for ValidateCase too
  v.set_case_textproto(BigCase((64 << 10) + 1, 0));
  v1::ValidateCaseResponse vr;
  const auto st = f.stub().ValidateCase(Ctx(kClientToken).get(), v, &vr);
  EXPECT_EQ(st.error_code(), StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("case.description: 65537 bytes"), std::string::npos);
  v1::ListRunsRequest l;
  v1::ListRunsResponse runs;
  ASSERT_TRUE(f.stub().ListRuns(Ctx(kClientToken).get(), l, &runs).ok());
  EXPECT_EQ(runs.runs_size(), 0);  // nothing queued
}

// A result file on a 40 x 40 grid (within the demo case's 40 x 150): every value of every field
// is `level` + 1e-3 x its cell index; /mean/p_axial has one value per row, as in the worker's.
std::string WriteGridResult(const std::string& path, double level) {
  {
    store::H5Writer w(path);
    std::vector<double> x(40), v(1600);
    for (int i = 0; i < 40; ++i) x[i] = 0.001 * (i + 0.5);
    w.WriteVector("/grid/x", x);
    w.WriteVector("/grid/y", x);
    for (int i = 0; i < 1600; ++i) v[i] = level + 1e-3 * i;
    for (const char* f : {"eps_s", "vp_x", "vp_y", "ug_x", "ug_y"}) {
      w.WriteMatrix(std::string("/mean/") + f, 40, 40, v);
    }
    w.WriteVector("/mean/p_axial", std::vector<double>(v.begin(), v.begin() + 40));  // one per row
    test_util::WriteResultIdentity(w);
    w.Commit();
  }
  return test_util::ReadText(path);
}

// The level of the k-th run's result: irregular, so that the order of the sums shows in the bits.
double Level(int k) { return 1.0 + 0.37 * k + 1e-3 * ((k * 7919) % 101); }

// 1,200 runs of one sweep point averaged with at most 256 open files (RLIMIT_NOFILE, as `ulimit -n
// 256`), uploaded in blocks of four in reverse order (so most updates have runs beyond the first
// unfinished one): the average holds every run, equals analysis::Summarize over the runs in run
// order bit for bit, equals a rebuild from scratch bit for bit, and the process's peak RSS grows by
// little while 1,200 x 64 KB of results are averaged.
TEST(ServiceAverage, TwelveHundredRunsAverageWithin256OpenFiles) {
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &old), 0);
  rlimit lim = old;
  lim.rlim_cur = std::min<rlim_t>(256, old.rlim_max);
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &lim), 0);
  ServerOptions o = SmallLimits();
  o.lease_seconds = 3600;
  ServerFixture f(o);
  constexpr int kRuns = 1200;
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  req.set_seed_count(kRuns);
  v1::SubmitEnsembleResponse sub;
  ASSERT_TRUE(f.stub().SubmitEnsemble(Ctx(kClientToken, 120).get(), req, &sub).ok());
  std::vector<v1::Lease> leases;
  for (int k = 0; k < kRuns; ++k) {
    v1::LeaseRunRequest l;
    l.set_worker_id("w");
    v1::LeaseRunResponse resp;
    ASSERT_TRUE(f.stub().LeaseRun(Ctx(kWorkerToken).get(), l, &resp).ok());
    ASSERT_EQ(resp.lease().run_id(), sub.run_ids(k));
    leases.push_back(resp.lease());
  }
  long rss_after_100 = 0;
  for (int b = 0; b < kRuns / 4; ++b) {
    for (int k = 4 * b + 3; k >= 4 * b; --k) {
      const std::string bytes = WriteGridResult(f.tmp() + "/up.h5", Level(k));
      auto ctx = Ctx(kWorkerToken);
      v1::UploadResultResponse resp;
      auto writer = f.stub().UploadResult(ctx.get(), &resp);
      v1::UploadResultRequest h;
      h.mutable_header()->set_run_id(leases[k].run_id());
      h.mutable_header()->set_lease_token(leases[k].lease_token());
      h.mutable_header()->set_total_bytes(bytes.size());
      h.mutable_header()->set_sha256(Sha256Hex(bytes));
      ASSERT_TRUE(writer->Write(h));
      for (std::size_t off = 0; off < bytes.size(); off += 64 << 10) {
        v1::UploadResultRequest d;
        d.set_data(bytes.substr(off, 64 << 10));
        ASSERT_TRUE(writer->Write(d));
      }
      writer->WritesDone();
      const auto st = writer->Finish();
      ASSERT_TRUE(st.ok()) << leases[k].run_id() << ": " << st.error_message();
    }
    if (b == 25) {
      ResetPeakRss();
      rss_after_100 = PeakRssKb();
    }
  }
  const long rss_growth_kb = PeakRssKb() - rss_after_100;
  const std::int64_t ens = store::ParseEnsembleName(sub.ensemble_id()).value();
  const std::string path = store::EnsembleAveragePath(f.tmp() + "/data", ens, 0);
  std::map<std::string, std::vector<double>> incremental;
  {
    store::H5Reader r(path);
    EXPECT_EQ(r.ReadIntAttribute("/", "n"), kRuns);
    EXPECT_EQ(r.ReadIntAttribute("/", "state_n"), kRuns);
    const auto ids = r.ReadVectorInt("/run_ids");
    ASSERT_EQ(ids.size(), static_cast<std::size_t>(kRuns));
    EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
    for (const char* g : {"/mean/", "/std/", "/ci95_low/", "/ci95_high/"}) {
      for (const char* fld : {"eps_s", "ug_y", "p_axial"})
        incremental[std::string(g) + fld] = r.ReadVector(std::string(g) + fld);
    }
  }
  for (int cell : {0, 777, 1599}) {
    std::vector<double> values;
    for (int k = 0; k < kRuns; ++k) values.push_back(Level(k) + 1e-3 * cell);
    const auto s = analysis::Summarize(values);
    EXPECT_EQ(incremental["/mean/eps_s"][cell], s.mean) << cell;
    EXPECT_EQ(incremental["/std/eps_s"][cell], s.stddev) << cell;
    EXPECT_EQ(incremental["/ci95_low/eps_s"][cell], s.ci95_low()) << cell;
    EXPECT_EQ(incremental["/ci95_high/ug_y"][cell], s.ci95_high()) << cell;
    if (cell < 40) {
      EXPECT_EQ(incremental["/std/p_axial"][cell], s.stddev) << cell;
    }
  }
  ASSERT_EQ(incremental["/mean/p_axial"].size(), 40u);  // a field of one value per row
  // Rebuilt from scratch (as at start-up without the file), streaming the 1,200 run files.
  std::filesystem::remove(path);
  f.server().service().UpdateAverage(ens, 0);
  store::H5Reader r(path);
  EXPECT_EQ(r.ReadIntAttribute("/", "n"), kRuns);
  for (const auto& [name, values] : incremental) EXPECT_EQ(r.ReadVector(name), values) << name;
  std::cout << "1200 runs averaged under RLIMIT_NOFILE " << lim.rlim_cur
            << "; peak RSS growth over the last 1100 uploads " << rss_growth_kb << " kB\n";
  if (!kSanitized) {
    EXPECT_LT(rss_growth_kb, 32 * 1024);  // all 1,200 result files in memory would be 77 MB
  }
  setrlimit(RLIMIT_NOFILE, &old);
}

// A run file whose averaged dataset declares more values than the case's grid holds is refused
// at upload, before a value is read (the dataset is chunked and never written, so the file is
// small however large the declaration).
TEST(ServiceAverage, OversizedDeclaredDatasetIsRefusedAtUpload) {
  ServerFixture f(SmallLimits());
  v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  v1::SubmitEnsembleResponse sub;
  ASSERT_TRUE(f.stub().SubmitEnsemble(Ctx(kClientToken).get(), req, &sub).ok());
  v1::LeaseRunRequest l;
  l.set_worker_id("w");
  v1::LeaseRunResponse lease;
  ASSERT_TRUE(f.stub().LeaseRun(Ctx(kWorkerToken).get(), l, &lease).ok());
  const std::string file = f.tmp() + "/huge.h5";
  {
    const hid_t h = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t g = H5Gcreate2(h, "/mean", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[2] = {1000000, 1000000}, chunk[2] = {16, 16};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    const hid_t d =
        H5Dcreate2(g, "eps_s", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Gclose(g);
    H5Fclose(h);
  }
  const std::string bytes = test_util::ReadText(file);
  ASSERT_LT(bytes.size(), 64u << 10);
  auto ctx = Ctx(kWorkerToken);
  v1::UploadResultResponse resp;
  auto writer = f.stub().UploadResult(ctx.get(), &resp);
  v1::UploadResultRequest h;
  h.mutable_header()->set_run_id(lease.lease().run_id());
  h.mutable_header()->set_lease_token(lease.lease().lease_token());
  h.mutable_header()->set_total_bytes(bytes.size());
  h.mutable_header()->set_sha256(Sha256Hex(bytes));
  writer->Write(h);
  v1::UploadResultRequest d;
  d.set_data(bytes);
  writer->Write(d);
  writer->WritesDone();
  const auto st = writer->Finish();
  EXPECT_EQ(st.error_code(), StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("/mean/eps_s declares 1000000 x 1000000 values"),
            std::string::npos)
      << st.error_message();
  EXPECT_NE(st.error_message().find("grid.ny x grid.nx = 150 x 40"), std::string::npos)
      << st.error_message();
  EXPECT_NE(st.error_message().find("at most 6000"), std::string::npos) << st.error_message();
  v1::GetRunRequest g;
  g.set_run_id(lease.lease().run_id());
  v1::Run run;
  ASSERT_TRUE(f.stub().GetRun(Ctx(kClientToken).get(), g, &run).ok());
  EXPECT_NE(run.state(), v1::SUCCEEDED);
}

// Plaintext off loopback: refused with the flag, the address and the rule, unless
// --insecure-plaintext is given, and then warned about at every start. Loopback and TLS need no
// flag and get no warning.
TEST(ServiceConfig, RefusesPlaintextOffLoopbackUnlessInsecurePlaintextAndWarns) {
  test_util::TempDir dir;
  ServerOptions o;
  o.data_dir = dir.path();
  o.client_tokens = {kClientToken};
  o.worker_tokens = {kWorkerToken};
  for (const char* listen : {"0.0.0.0:0", "[::]:0", "127.example.com:0"}) {
    o.listen = listen;
    try {
      RiserServer s(o);
      FAIL() << "a plaintext server must not listen on " << listen;
    } catch (const ServerConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(std::string("--listen ") + listen), std::string::npos) << m;
      EXPECT_NE(m.find("loopback"), std::string::npos) << m;
      EXPECT_NE(m.find("--insecure-plaintext"), std::string::npos) << m;
      EXPECT_NE(m.find("--tls-cert"), std::string::npos) << m;
    }
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() + "/riser.db"));  // refused before anything

  std::ostringstream log;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(log);
  auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("test", sink));
  o.listen = "0.0.0.0:0";
  o.insecure_plaintext = true;
  for (int start = 0; start < 2; ++start) {
    RiserServer s(o);
    EXPECT_GT(s.port(), 0);
    s.Shutdown();
  }
  o.listen = "127.0.0.1:0";
  {
    RiserServer s(o);  // loopback: no warning
    s.Shutdown();
  }
  spdlog::set_default_logger(previous);
  const std::string text = log.str();
  std::size_t warnings = 0;
  for (auto at = text.find("without TLS (--insecure-plaintext)"); at != std::string::npos;
       at = text.find("without TLS (--insecure-plaintext)", at + 1)) {
    ++warnings;
  }
  EXPECT_EQ(warnings, 2u) << text;  // once per start off loopback, none on loopback
  EXPECT_NE(text.find("--listen 0.0.0.0:0"), std::string::npos) << text;
  EXPECT_TRUE(PlaintextWarning(o).empty());
  o.listen = "0.0.0.0:0";
  o.tls_cert_file = "cert.pem";
  EXPECT_TRUE(PlaintextWarning(o).empty());  // TLS: nothing to warn about
}

// The CLI refuses to send its token in plaintext to a server off loopback (exit code 2, the
// address and the way out in the message) unless --insecure-plaintext is given, then it warns.
TEST(ServiceConfig, CliRefusesTokenInPlaintextOffLoopbackUnlessInsecurePlaintext) {
  client::ConnectionFlags c;
  c.server = "192.0.2.7:50051";
  c.token = kClientToken;
  std::ostringstream err;
  const auto refused = client::Connect(c, err);
  EXPECT_EQ(refused.conn, nullptr);
  EXPECT_EQ(refused.exit_code, client::kExitBadInput);
  EXPECT_NE(err.str().find("--server 192.0.2.7:50051"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("--insecure-plaintext"), std::string::npos) << err.str();
  c.insecure_plaintext = true;
  std::ostringstream warned;
  const auto allowed = client::Connect(c, warned);
  EXPECT_NE(allowed.conn, nullptr);
  EXPECT_EQ(allowed.exit_code, 0);
  EXPECT_NE(warned.str().find("warning: sending the token in plaintext to 192.0.2.7:50051"),
            std::string::npos)
      << warned.str();
  c.insecure_plaintext = false;
  c.server = "127.0.0.1:50051";
  std::ostringstream quiet;
  EXPECT_NE(client::Connect(c, quiet).conn, nullptr);
  EXPECT_EQ(quiet.str(), "");
}

// TLS with a self-signed certificate for 127.0.0.1 made by the openssl command line tool.
TEST(ServiceTls, ServesOverTlsWithCertificateAndKeyFiles) {
  test_util::TempDir dir;
  const std::string cert = dir.path() + "/cert.pem", key = dir.path() + "/key.pem";
  const std::string cmd =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
      "-addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout " +
      key + " -out " + cert + " >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "no openssl command to make a certificate";
  ServerOptions o;
  o.tls_cert_file = cert;
  o.tls_key_file = key;
  ServerFixture f(o);
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = test_util::ReadText(cert);
  auto stub = v1::Riser::NewStub(grpc::CreateChannel(f.address(), grpc::SslCredentials(ssl)));
  v1::ValidateCaseRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  v1::ValidateCaseResponse resp;
  const auto st = stub->ValidateCase(Ctx(kClientToken).get(), req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  // A plaintext client cannot talk to it.
  EXPECT_FALSE(f.stub().ValidateCase(Ctx(kClientToken, 2).get(), req, &resp).ok());
}

// ------------------------------------------------------------------ the CLI's noise column

// `riser metrics` and `riser ensemble` run in process against the server. Three seeds upload
// noise_dominated for wall_y10 (1, 1, 0) and wall_y20 (0, 0, 0); wall_y30 has no verdict (as a
// result from before the noise null model) and `steps` is run-level, as is the server's
// wall_time_s.
class CliNoiseColumnTest : public ServiceTest {
 protected:
  struct CliResult {
    int exit_code = -1;
    std::string out;
    std::string err;
  };

  void SetUp() override {
    const auto sub = Submit(3);
    ASSERT_EQ(sub.run_ids_size(), 3);
    ensemble_id_ = sub.ensemble_id();
    run_ids_.assign(sub.run_ids().begin(), sub.run_ids().end());
    for (int k = 0; k < 3; ++k) {
      const auto lease = Lease();
      ASSERT_EQ(lease.run_id(), run_ids_[k]);
      v1::UploadResultResponse up;
      const auto st = Upload(lease, ResultFile(k + 1.0),
                             {{"wall_y10", "frequency_hz", 2.0 + k},
                              {"wall_y10", "noise_dominated", k < 2 ? 1.0 : 0.0},
                              {"wall_y20", "frequency_hz", 5.0 + k},
                              {"wall_y20", "noise_dominated", 0.0},
                              {"wall_y30", "frequency_hz", 8.0 + k},
                              {"", "steps", 10.0 + k}},
                             &up);
      ASSERT_TRUE(st.ok()) << st.error_message();
    }
  }

  // `riser ARGS... --server <this server> --token <client token>`.
  CliResult Riser(std::vector<std::string> args) {
    args.insert(args.begin(), "riser");
    for (const std::string& a :
         {std::string("--server"), f_.address(), std::string("--token"), kClientToken}) {
      args.push_back(a);
    }
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    CLI::App app;
    client::CommandSet service(app, client::ServiceCommandList());
    CliResult r;
    try {
      app.parse(static_cast<int>(argv.size()), argv.data());
    } catch (const CLI::ParseError& e) {
      r.err = e.what();
      return r;
    }
    std::ostringstream out, err;
    r.exit_code = service.Run(out, err).value_or(-1);
    r.out = out.str();
    r.err = err.str();
    return r;
  }

  // The rows of the text table whose header line starts with `first_column`, each cell by its
  // column's name (cells hold no spaces here); the table ends at a blank line.
  static std::vector<std::map<std::string, std::string>> TableRows(
      const std::string& text, const std::string& first_column) {
    std::istringstream in(text);
    std::string line;
    std::vector<std::string> header;
    std::vector<std::map<std::string, std::string>> rows;
    while (std::getline(in, line)) {
      std::istringstream words(line);
      std::vector<std::string> cells;
      for (std::string w; words >> w;) cells.push_back(w);
      if (header.empty()) {
        if (!cells.empty() && cells[0] == first_column) header = cells;
        continue;
      }
      if (cells.empty()) break;
      EXPECT_EQ(cells.size(), header.size()) << line;
      std::map<std::string, std::string> row;
      for (std::size_t k = 0; k < cells.size() && k < header.size(); ++k) row[header[k]] = cells[k];
      rows.push_back(row);
    }
    return rows;
  }

  // CSV lines (no quoted cells here) split at the commas; the header first.
  static std::vector<std::vector<std::string>> CsvLines(const std::string& text) {
    std::vector<std::vector<std::string>> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> cells;
      std::size_t start = 0;
      while (true) {
        const std::size_t comma = line.find(',', start);
        cells.push_back(line.substr(start, comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      lines.push_back(cells);
    }
    return lines;
  }

  static constexpr const char* kMetricsLegend =
      "noise: yes = the probe's cluster statistics are not distinguishable from its noise null "
      "model (docs/analysis.md)";
  static constexpr const char* kEnsembleLegend =
      "noise: k/n = in k of the n runs the probe's cluster statistics are not distinguishable "
      "from its noise null model (docs/analysis.md)";

  std::string ensemble_id_;
  std::vector<std::string> run_ids_;
};

TEST_F(CliNoiseColumnTest, MetricsTableSaysYesNoOrDashPerRunAndProbe) {
  const auto r = Riser({"metrics", ensemble_id_});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  const auto rows = TableRows(r.out, "run");
  ASSERT_EQ(rows.size(), 3u * 7u) << r.out;  // with the server's wall_time_s
  for (const auto& row : rows) {
    SCOPED_TRACE(row.at("run") + " " + row.at("probe") + " " + row.at("metric"));
    const bool first_two = row.at("run") == run_ids_[0] || row.at("run") == run_ids_[1];
    if (row.at("probe") == "wall_y10") {
      EXPECT_EQ(row.at("noise"), first_two ? "yes" : "no");
    } else if (row.at("probe") == "wall_y20") {
      EXPECT_EQ(row.at("noise"), "no");
    } else {
      EXPECT_EQ(row.at("noise"), "-");  // wall_y30 (no verdict), the run-level steps, wall_time_s
    }
  }
  EXPECT_NE(r.out.find(std::string("\n\n") + kMetricsLegend + "\n"), std::string::npos) << r.out;
}

TEST_F(CliNoiseColumnTest, MetricsCsvHasTheNoiseColumnEmptyWithoutAVerdictAndNoLegend) {
  const auto r = Riser({"metrics", run_ids_[2], "--csv"});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  const auto lines = CsvLines(r.out);
  ASSERT_EQ(lines.size(), 1u + 7u) << r.out;
  EXPECT_EQ(lines[0], (std::vector<std::string>{"run", "sweep_point", "seed", "probe", "noise",
                                                "metric", "value"}));
  std::map<std::pair<std::string, std::string>, std::string> noise;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    ASSERT_EQ(lines[k].size(), 7u) << r.out;
    EXPECT_EQ(lines[k][0], run_ids_[2]);
    noise[{lines[k][3], lines[k][5]}] = lines[k][4];
  }
  EXPECT_EQ(noise.at({"wall_y10", "frequency_hz"}), "no");
  EXPECT_EQ(noise.at({"wall_y10", "noise_dominated"}), "no");
  EXPECT_EQ(noise.at({"wall_y20", "frequency_hz"}), "no");
  EXPECT_EQ(noise.at({"wall_y30", "frequency_hz"}), "");
  EXPECT_EQ(noise.at({"", "steps"}), "");
  EXPECT_EQ(r.out.find("noise:"), std::string::npos) << r.out;

  const auto first = CsvLines(Riser({"metrics", run_ids_[0], "--csv"}).out);
  for (std::size_t k = 1; k < first.size(); ++k) {
    if (first[k][3] == "wall_y10") {
      EXPECT_EQ(first[k][4], "yes") << first[k][5];
    }
  }
}

TEST_F(CliNoiseColumnTest, MetricsFilteredByMetricJoinsTheNoiseRowsOfASecondQuery) {
  const auto r = Riser({"metrics", ensemble_id_, "--metric", "frequency_hz", "--csv"});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  const auto lines = CsvLines(r.out);
  ASSERT_EQ(lines.size(), 1u + 9u) << r.out;
  std::map<std::pair<std::string, std::string>, std::string> noise;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k][5], "frequency_hz");  // the noise rows themselves are not listed
    noise[{lines[k][0], lines[k][3]}] = lines[k][4];
  }
  EXPECT_EQ(noise.at({run_ids_[0], "wall_y10"}), "yes");
  EXPECT_EQ(noise.at({run_ids_[1], "wall_y10"}), "yes");
  EXPECT_EQ(noise.at({run_ids_[2], "wall_y10"}), "no");
  for (const auto& run : run_ids_) {
    EXPECT_EQ(noise.at({run, "wall_y20"}), "no");
    EXPECT_EQ(noise.at({run, "wall_y30"}), "");
  }

  // With --probe as well: the second query keeps the probe filter.
  const auto one =
      Riser({"metrics", ensemble_id_, "--probe", "wall_y10", "--metric", "frequency_hz"});
  ASSERT_EQ(one.exit_code, client::kExitOk) << one.err;
  const auto rows = TableRows(one.out, "run");
  ASSERT_EQ(rows.size(), 3u) << one.out;
  EXPECT_EQ(rows[0].at("noise"), "yes");
  EXPECT_EQ(rows[1].at("noise"), "yes");
  EXPECT_EQ(rows[2].at("noise"), "no");
  EXPECT_NE(one.out.find(kMetricsLegend), std::string::npos) << one.out;

  // A probe without a verdict: no legend.
  const auto old = Riser({"metrics", ensemble_id_, "--probe", "wall_y30"});
  ASSERT_EQ(old.exit_code, client::kExitOk) << old.err;
  for (const auto& row : TableRows(old.out, "run")) EXPECT_EQ(row.at("noise"), "-");
  EXPECT_EQ(old.out.find("noise:"), std::string::npos) << old.out;
}

TEST_F(CliNoiseColumnTest, MetricsJsonIsTheRawAnswerWithoutTheNoiseJoin) {
  const auto r = Riser({"metrics", ensemble_id_, "--metric", "frequency_hz", "--json"});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  v1::QueryMetricsResponse rows;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(r.out, &rows).ok()) << r.out;
  EXPECT_EQ(rows.rows_size(), 9);
  for (const auto& row : rows.rows()) EXPECT_EQ(row.metric(), "frequency_hz");
  EXPECT_EQ(r.out.find("noise"), std::string::npos) << r.out;
}

TEST_F(CliNoiseColumnTest, EnsembleTableCountsTheFlaggedSeedsAsKOfN) {
  const auto r = Riser({"ensemble", ensemble_id_});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  const auto rows = TableRows(r.out, "sweep_point");
  // Two metrics of wall_y10 and of wall_y20, one of wall_y30, steps and wall_time_s.
  ASSERT_EQ(rows.size(), 7u) << r.out;
  for (const auto& row : rows) {
    SCOPED_TRACE(row.at("probe") + " " + row.at("metric"));
    EXPECT_EQ(row.at("n"), "3");
    if (row.at("probe") == "wall_y10") {
      EXPECT_EQ(row.at("noise"), "2/3");
    } else if (row.at("probe") == "wall_y20") {
      EXPECT_EQ(row.at("noise"), "0/3");
    } else {
      EXPECT_EQ(row.at("noise"), "-");
    }
  }
  EXPECT_NE(r.out.find(std::string("\n\n") + kEnsembleLegend + "\n"), std::string::npos) << r.out;

  const auto csv = Riser({"ensemble", ensemble_id_, "--csv"});
  ASSERT_EQ(csv.exit_code, client::kExitOk) << csv.err;
  const auto lines = CsvLines(csv.out);
  ASSERT_EQ(lines.size(), 1u + 7u) << csv.out;
  EXPECT_EQ(lines[0], (std::vector<std::string>{"sweep_point", "sweep", "probe", "noise", "metric",
                                                "n", "mean", "std", "ci95_low", "ci95_high"}));
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const std::string& probe = lines[k][2];
    EXPECT_EQ(lines[k][3], probe == "wall_y10"   ? "2/3"
                           : probe == "wall_y20" ? "0/3"
                                                 : "")
        << probe << " " << lines[k][4];
  }
  EXPECT_EQ(csv.out.find("noise:"), std::string::npos) << csv.out;
}

TEST_F(CliNoiseColumnTest, EnsembleFilteredByMetricTakesKOfNFromASecondCall) {
  const auto r = Riser({"ensemble", ensemble_id_, "--metric", "frequency_hz", "--csv"});
  ASSERT_EQ(r.exit_code, client::kExitOk) << r.err;
  const auto lines = CsvLines(r.out);
  ASSERT_EQ(lines.size(), 1u + 3u) << r.out;
  std::map<std::string, std::string> noise;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k][4], "frequency_hz");
    noise[lines[k][2]] = lines[k][3];
  }
  EXPECT_EQ(noise, (std::map<std::string, std::string>{
                       {"wall_y10", "2/3"}, {"wall_y20", "0/3"}, {"wall_y30", ""}}));

  const auto one =
      Riser({"ensemble", ensemble_id_, "--probe", "wall_y20", "--metric", "frequency_hz"});
  ASSERT_EQ(one.exit_code, client::kExitOk) << one.err;
  const auto rows = TableRows(one.out, "sweep_point");
  ASSERT_EQ(rows.size(), 1u) << one.out;
  EXPECT_EQ(rows[0].at("noise"), "0/3");
  EXPECT_NE(one.out.find(kEnsembleLegend), std::string::npos) << one.out;

  const auto json = Riser({"ensemble", ensemble_id_, "--metric", "frequency_hz", "--json"});
  ASSERT_EQ(json.exit_code, client::kExitOk) << json.err;
  v1::EnsembleStats stats;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json.out, &stats).ok()) << json.out;
  EXPECT_EQ(stats.stats_size(), 3);
  for (const auto& m : stats.stats()) EXPECT_EQ(m.metric(), "frequency_hz");
}

}  // namespace
}  // namespace riser::server
