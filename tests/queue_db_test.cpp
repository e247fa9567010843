// The durable queue (store/queue_db.h) on a real SQLite file: the run state machine, leases and
// their expiry under an injected clock, attempts, cancellation, uploads, ensemble statistics,
// crash safety, and the seeds of ensemble runs.
#include "store/queue_db.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "casespec/case_file.h"
#include "casespec/run_seed.h"
#include "server/ensemble_plan.h"
#include "server/file_io.h"
#include "service_test_util.h"

namespace riser::store {
namespace {

using test_util::CaseText;
using test_util::TempDir;

constexpr std::int64_t kLeaseMs = 30000;

// A queue on a file in a temporary directory, with a clock the test moves by hand.
class QueueDbTest : public ::testing::Test {
 protected:
  void SetUp() override { Open(); }
  void Open() {
    db_.reset();
    db_ = std::make_unique<QueueDb>(dir_.path() + "/q.db", [this] { return now_.load(); });
  }

  // An ensemble of the demo case with `seeds` seeds (and an optional sweep), queued.
  SubmitOutcome Submit(
      std::uint32_t seeds, std::uint32_t max_attempts = 3,
      const std::vector<std::pair<std::string, std::vector<std::string>>>& sweep = {}) {
    riser::v1::SubmitEnsembleRequest req;
    req.set_case_textproto(CaseText("riser_demo"));
    req.set_seed_count(seeds);
    req.set_max_attempts(max_attempts);
    for (const auto& [path, values] : sweep) {
      auto* ax = req.add_sweep();
      ax->set_path(path);
      for (const auto& v : values) ax->add_values(v);
    }
    NewEnsemble plan;
    const auto st = server::PlanEnsemble(req, &plan);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return db_->Submit(plan);
  }

  // A result file staged for upload: `content` written to a .part file in the run's directory.
  StagedFile Stage(std::int64_t run_id, const std::string& content, const std::string& tag = "a") {
    const std::string dir = dir_.path() + "/runs/run-" + std::to_string(run_id);
    std::filesystem::create_directories(dir);
    StagedFile f;
    f.part_path = dir + "/result.h5." + tag + ".part";
    f.final_path = dir + "/result.h5";
    std::ofstream(f.part_path, std::ios::binary) << content;
    f.bytes = content.size();
    f.sha256 = server::Sha256Hex(content);
    return f;
  }

  TempDir dir_;
  std::atomic<std::int64_t> now_{1'700'000'000'000};
  std::unique_ptr<QueueDb> db_;
};

TEST_F(QueueDbTest, RunGoesQueuedLeasedRunningSucceeded) {
  const auto sub = Submit(2);
  ASSERT_EQ(sub.run_ids.size(), 2u);
  EXPECT_EQ(db_->GetRun(sub.run_ids[0]).state, RunState::kQueued);

  const auto lease = db_->Lease("w1", 2, kLeaseMs);
  ASSERT_TRUE(lease);
  EXPECT_EQ(lease->run_id, sub.run_ids[0]);  // the oldest queued run first
  EXPECT_EQ(lease->lease_token.size(), 32u);
  EXPECT_EQ(lease->attempt, 1u);
  EXPECT_EQ(lease->expires_ms, now_ + kLeaseMs);
  auto r = db_->GetRun(lease->run_id);
  EXPECT_EQ(r.state, RunState::kLeased);
  EXPECT_EQ(r.worker_id, "w1");
  EXPECT_EQ(r.attempts_used, 1u);

  now_ += 1000;
  Progress p;
  p.sim_time_s = 0.5;
  p.end_time_s = 4.0;
  p.step = 100;
  const auto hb = db_->Heartbeat(lease->run_id, lease->lease_token, p, kLeaseMs);
  EXPECT_FALSE(hb.cancel);
  EXPECT_EQ(hb.expires_ms, now_ + kLeaseMs);
  r = db_->GetRun(lease->run_id);
  EXPECT_EQ(r.state, RunState::kRunning);
  EXPECT_EQ(r.progress.step, 100u);
  EXPECT_DOUBLE_EQ(r.progress.sim_time_s, 0.5);

  const auto up = db_->CompleteUpload(lease->run_id, lease->lease_token,
                                      Stage(lease->run_id, "result bytes"), {{"", "steps", 100}});
  EXPECT_FALSE(up.duplicate);
  EXPECT_EQ(up.run.state, RunState::kSucceeded);
  EXPECT_EQ(up.run.result_bytes, 12u);
  ASSERT_EQ(up.run.attempts.size(), 1u);
  EXPECT_EQ(up.run.attempts[0].outcome, "succeeded");
  EXPECT_TRUE(std::filesystem::exists(up.run.result_path));

  const auto e = db_->GetEnsemble(sub.ensemble_id);
  EXPECT_EQ(e.succeeded, 1u);
  EXPECT_EQ(e.queued, 1u);
  EXPECT_EQ(e.total, 2u);
}

TEST_F(QueueDbTest, ExpiredLeaseRequeuesAndSpendsTheAttempt) {
  const auto sub = Submit(1);
  const auto first = db_->Lease("w1", 1, kLeaseMs);
  ASSERT_TRUE(first);
  now_ += kLeaseMs - 1;
  EXPECT_EQ(db_->ReapExpired(), 0);  // one millisecond before the expiry: still held
  now_ += 1;
  EXPECT_EQ(db_->ReapExpired(), 1);
  auto r = db_->GetRun(sub.run_ids[0]);
  EXPECT_EQ(r.state, RunState::kQueued);
  EXPECT_EQ(r.attempts_used, 1u);  // the expired attempt counts
  ASSERT_EQ(r.attempts.size(), 1u);
  EXPECT_EQ(r.attempts[0].outcome, "lease expired");
  EXPECT_EQ(r.attempts[0].ended_ms, now_.load());

  try {
    db_->Heartbeat(sub.run_ids[0], first->lease_token, {}, kLeaseMs);
    FAIL() << "a heartbeat on an expired lease must be refused";
  } catch (const QueueError& e) {
    EXPECT_EQ(e.kind(), QueueError::Kind::kLeaseLost);
    EXPECT_NE(std::string(e.what()).find("lease lost"), std::string::npos);
  }
  const auto second = db_->Lease("w2", 1, kLeaseMs);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->attempt, 2u);
  EXPECT_NE(second->lease_token, first->lease_token);
  EXPECT_EQ(db_->GetRun(sub.run_ids[0]).attempts_used, 2u);
}

TEST_F(QueueDbTest, HeartbeatAfterExpiryReapsTheLeaseItself) {
  const auto sub = Submit(1);
  const auto l = db_->Lease("w1", 1, kLeaseMs);
  now_ += kLeaseMs + 5;
  EXPECT_THROW(db_->Heartbeat(l->run_id, l->lease_token, {}, kLeaseMs), QueueError);
  // The refusal committed the expiry: the run is queued again without waiting for the reaper.
  EXPECT_EQ(db_->GetRun(sub.run_ids[0]).state, RunState::kQueued);
  EXPECT_EQ(db_->ReapExpired(), 0);
}

TEST_F(QueueDbTest, SpentAttemptsFailTheRunWithEveryReason) {
  const auto sub = Submit(1, /*max_attempts=*/3);
  ASSERT_TRUE(db_->Lease("w1", 1, kLeaseMs));
  now_ += kLeaseMs;
  EXPECT_EQ(db_->ReapExpired(), 1);
  const auto l2 = db_->Lease("w2", 1, kLeaseMs);
  auto r = db_->FailRun(l2->run_id, l2->lease_token, "worker out of memory", true);
  EXPECT_EQ(r.state, RunState::kQueued);  // retryable, one attempt left
  const auto l3 = db_->Lease("w3", 1, kLeaseMs);
  ASSERT_TRUE(l3);
  now_ += kLeaseMs;
  EXPECT_EQ(db_->ReapExpired(), 1);
  r = db_->GetRun(sub.run_ids[0]);
  EXPECT_EQ(r.state, RunState::kFailed);
  EXPECT_EQ(r.attempts_used, 3u);
  EXPECT_EQ(r.error,
            "attempt 1 (w1): lease expired; attempt 2 (w2): worker out of memory; attempt 3 (w3): "
            "lease expired; no attempts left");
  EXPECT_GT(r.finished_ms, 0);
  EXPECT_FALSE(db_->Lease("w4", 1, kLeaseMs));
}

TEST_F(QueueDbTest, NonRetryableFailureFailsAtOnce) {
  const auto sub = Submit(1);
  const auto l = db_->Lease("w1", 1, kLeaseMs);
  const auto r =
      db_->FailRun(l->run_id, l->lease_token,
                   "diverged: gas velocity not finite at step 1234, t = 0.0617 s", false);
  EXPECT_EQ(r.state, RunState::kFailed);
  EXPECT_EQ(r.error,
            "attempt 1 (w1): diverged: gas velocity not finite at step 1234, t = 0.0617 s");
  EXPECT_FALSE(db_->Lease("w1", 1, kLeaseMs));
}

TEST_F(QueueDbTest, CancelQueuedAndRunningRuns) {
  const auto sub = Submit(3);
  // A queued run never starts.
  EXPECT_EQ(db_->CancelRun(sub.run_ids[0]).state, RunState::kCancelled);
  const auto l = db_->Lease("w1", 1, kLeaseMs);
  ASSERT_EQ(l->run_id, sub.run_ids[1]);
  // A running one is told through its next heartbeat and may not upload.
  const auto c = db_->CancelRun(l->run_id);
  EXPECT_EQ(c.state, RunState::kCancelled);
  EXPECT_TRUE(c.cancel_requested);
  EXPECT_TRUE(db_->Heartbeat(l->run_id, l->lease_token, {}, kLeaseMs).cancel);
  try {
    db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, "x"), {});
    FAIL() << "an upload for a cancelled run must be refused";
  } catch (const QueueError& e) {
    EXPECT_EQ(e.kind(), QueueError::Kind::kLeaseLost);
    EXPECT_NE(std::string(e.what()).find("cancelled"), std::string::npos);
  }
  // Finished runs cannot be cancelled.
  try {
    db_->CancelRun(sub.run_ids[0]);
    FAIL();
  } catch (const QueueError& e) {
    EXPECT_EQ(e.kind(), QueueError::Kind::kFailedPrecondition);
    EXPECT_NE(std::string(e.what()).find("CANCELLED"), std::string::npos);
  }
  const auto e = db_->CancelEnsemble(sub.ensemble_id);
  EXPECT_EQ(e.cancelled, 3u);
  EXPECT_FALSE(db_->Lease("w1", 1, kLeaseMs));
}

TEST_F(QueueDbTest, UploadFromALostLeaseIsRefusedAndStoresNothing) {
  const auto sub = Submit(1);
  const auto a = db_->Lease("wa", 1, kLeaseMs);
  now_ += kLeaseMs;
  db_->ReapExpired();
  const auto b = db_->Lease("wb", 1, kLeaseMs);
  ASSERT_EQ(b->run_id, a->run_id);
  const StagedFile late = Stage(a->run_id, "late bytes", "a");
  EXPECT_THROW(db_->CheckUpload(a->run_id, a->lease_token, late.sha256), QueueError);
  try {
    db_->CompleteUpload(a->run_id, a->lease_token, late, {{"", "steps", 1}});
    FAIL() << "the old lease's upload must be refused";
  } catch (const QueueError& e) {
    EXPECT_EQ(e.kind(), QueueError::Kind::kLeaseLost);
  }
  EXPECT_FALSE(std::filesystem::exists(late.final_path));
  EXPECT_EQ(db_->GetRun(a->run_id).state, RunState::kLeased);
  EXPECT_TRUE(db_->QueryMetrics({}).rows.empty());
  // The current holder's upload goes through.
  const auto up = db_->CompleteUpload(b->run_id, b->lease_token, Stage(b->run_id, "good", "b"),
                                      {{"", "steps", 2}});
  EXPECT_EQ(up.run.state, RunState::kSucceeded);
}

TEST_F(QueueDbTest, RepeatedUploadIsIdempotent) {
  Submit(1);
  const auto l = db_->Lease("w1", 1, kLeaseMs);
  const std::vector<MetricValue> metrics = {{"p1", "count", 3}, {"", "steps", 10}};
  EXPECT_FALSE(
      db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, "R"), metrics).duplicate);
  EXPECT_TRUE(db_->CheckUpload(l->run_id, l->lease_token, server::Sha256Hex("R")));
  const auto again = db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, "R"), metrics);
  EXPECT_TRUE(again.duplicate);
  EXPECT_EQ(again.run.state, RunState::kSucceeded);
  EXPECT_EQ(db_->QueryMetrics({}).rows.size(), 2u);  // no second copy of the rows
  // The same lease with a different file is not a duplicate but a conflict.
  EXPECT_THROW(db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, "other"), metrics),
               QueueError);
}

TEST_F(QueueDbTest, ReleaseKeepsTheAttemptAndTheCheckpoint) {
  const auto sub = Submit(1, 1);
  const auto l = db_->Lease("w1", 1, kLeaseMs);
  StagedFile ck = Stage(l->run_id, "checkpoint", "ck");
  ck.final_path = std::filesystem::path(ck.final_path).parent_path() / "checkpoint.bin";
  Progress p;
  p.step = 500;
  const auto r = db_->ReleaseRun(l->run_id, l->lease_token, ck, p);
  EXPECT_EQ(r.state, RunState::kQueued);
  EXPECT_EQ(r.attempts_used, 0u);  // released: not spent (max_attempts is 1 here)
  EXPECT_TRUE(r.has_checkpoint);
  EXPECT_EQ(r.attempts[0].outcome, "released");
  EXPECT_EQ(r.progress.step, 500u);
  const auto l2 = db_->Lease("w2", 1, kLeaseMs);
  ASSERT_TRUE(l2);
  EXPECT_TRUE(l2->has_checkpoint);
  EXPECT_EQ(l2->attempt, 2u);
  const auto f = db_->Checkpoint(l2->run_id, l2->lease_token);
  EXPECT_EQ(f.sha256, server::Sha256Hex("checkpoint"));
  EXPECT_EQ(test_util::ReadText(f.final_path), "checkpoint");
  EXPECT_THROW(db_->Checkpoint(l2->run_id, l->lease_token), QueueError);
  EXPECT_EQ(db_->GetRun(sub.run_ids[0]).attempts_used, 1u);
}

// Three seeds whose metric takes 1, 2 and 4:
//   mean = 7/3 = 2.333333,
//   s^2 = ((1 - 7/3)^2 + (2 - 7/3)^2 + (4 - 7/3)^2) / 2 = (16/9 + 1/9 + 25/9) / 2 = 7/3,
//   s = sqrt(7/3) = 1.5275252,
//   t(0.975, 2) = 4.3026527: Student's t with 2 degrees of freedom has F(t) = 1/2 + t / (2
//   sqrt(2 + t^2)); F(t) = 0.975 gives t / sqrt(2 + t^2) = 0.95, t^2 = 0.9025 * 2 / 0.0975 =
//   18.512821, t = 4.3026527;
//   half-width = t s / sqrt(3) = 4.3026527 * 1.5275252 / 1.7320508 = 3.7945810.
// After the first run alone: n = 1, stddev 0, CI = [mean, mean]. After two (1, 2): mean 1.5,
//   s = sqrt(0.5) = 0.7071068, t(0.975, 1) = tan(0.475 pi) = 12.706205, half-width =
//   12.706205 * 0.7071068 / sqrt(2) = 6.3531024.
TEST_F(QueueDbTest, EnsembleStatisticsEqualTheHandComputation) {
  const auto sub = Submit(3);
  const double values[] = {1, 2, 4};
  auto stat = [&] {
    const auto s = db_->GetStats(sub.ensemble_id, "p1", "frequency_hz");
    EXPECT_EQ(s.size(), 1u);
    return s.at(0);
  };
  for (int k = 0; k < 3; ++k) {
    const auto l = db_->Lease("w", 1, kLeaseMs);
    db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, std::to_string(k)),
                        {{"p1", "frequency_hz", values[k]}, {"", "steps", 100.0 + k}});
    const auto s = stat();
    EXPECT_EQ(s.n, static_cast<std::uint32_t>(k + 1));
    if (k == 0) {
      EXPECT_DOUBLE_EQ(s.mean, 1.0);
      EXPECT_DOUBLE_EQ(s.stddev, 0.0);
      EXPECT_DOUBLE_EQ(s.ci95_low, 1.0);
      EXPECT_DOUBLE_EQ(s.ci95_high, 1.0);
    } else if (k == 1) {
      EXPECT_NEAR(s.mean, 1.5, 1e-12);
      EXPECT_NEAR(s.stddev, 0.7071068, 1e-7);
      EXPECT_NEAR(s.ci95_high - s.mean, 6.3531024, 1e-5);
    }
  }
  const auto s = stat();
  EXPECT_NEAR(s.mean, 7.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.stddev, 1.5275252, 1e-7);
  EXPECT_NEAR(s.ci95_low, 7.0 / 3.0 - 3.7945810, 1e-5);
  EXPECT_NEAR(s.ci95_high, 7.0 / 3.0 + 3.7945810, 1e-5);
  // Run-level metrics (probe "") get statistics too: steps 100, 101, 102.
  const auto steps = db_->GetStats(sub.ensemble_id, "", "steps");
  ASSERT_EQ(steps.size(), 1u);
  EXPECT_DOUBLE_EQ(steps[0].mean, 101.0);
}

TEST_F(QueueDbTest, StatisticsAreKeptPerSweepPoint) {
  const auto sub = Submit(2, 3, {{"gas.superficial_velocity_m_s", {"5.0", "6.0"}}});
  ASSERT_EQ(sub.run_ids.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    const auto l = db_->Lease("w", 1, kLeaseMs);
    db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, std::to_string(k)),
                        {{"p", "m", static_cast<double>(k)}});
  }
  const auto s = db_->GetStats(sub.ensemble_id, "", "");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].sweep_point, 0u);
  EXPECT_DOUBLE_EQ(s[0].mean, 0.5);  // runs 0, 1
  EXPECT_EQ(s[1].sweep_point, 1u);
  EXPECT_DOUBLE_EQ(s[1].mean, 2.5);  // runs 2, 3
  const auto r = db_->GetRun(sub.run_ids[2]);
  ASSERT_EQ(r.sweep.size(), 1u);
  EXPECT_EQ(r.sweep[0].value, "6.0");
  MetricFilter f;
  f.sweep_point = 1;
  EXPECT_EQ(db_->QueryMetrics(f).rows.size(), 2u);
}

TEST_F(QueueDbTest, PagesOfRunsAndMetricsCoverEverythingOnce) {
  const auto sub = Submit(7);
  for (int k = 0; k < 7; ++k) {
    const auto l = db_->Lease("w", 1, kLeaseMs);
    db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, std::to_string(k)),
                        {{"a", "m", 1.0 * k}, {"b", "m", 2.0 * k}});
  }
  RunFilter rf;
  rf.ensemble_id = sub.ensemble_id;
  rf.limit = 3;
  std::vector<std::int64_t> ids;
  do {
    const auto page = db_->ListRuns(rf);
    for (const auto& r : page.runs) ids.push_back(r.id);
    rf.after_id = page.next;
  } while (rf.after_id);
  EXPECT_EQ(ids, sub.run_ids);
  MetricFilter mf;
  mf.limit = 4;
  std::size_t rows = 0;
  do {
    const auto page = db_->QueryMetrics(mf);
    rows += page.rows.size();
    mf.after = page.next;
  } while (mf.after);
  EXPECT_EQ(rows, 14u);
  mf = {};
  mf.probe = "b";
  EXPECT_EQ(db_->QueryMetrics(mf).rows.size(), 7u);
  rf = {};
  rf.state_mask = 1u << static_cast<int>(RunState::kQueued);
  EXPECT_TRUE(db_->ListRuns(rf).runs.empty());
}

TEST_F(QueueDbTest, UnknownIdsAreNotFoundNamingTheId) {
  try {
    db_->GetRun(4242);
    FAIL();
  } catch (const QueueError& e) {
    EXPECT_EQ(e.kind(), QueueError::Kind::kNotFound);
    EXPECT_NE(std::string(e.what()).find("run-4242"), std::string::npos);
  }
  try {
    db_->GetEnsemble(77);
    FAIL();
  } catch (const QueueError& e) {
    EXPECT_NE(std::string(e.what()).find("ens-77"), std::string::npos);
  }
}

TEST_F(QueueDbTest, IdempotencyKeyReturnsTheFirstSubmission) {
  riser::v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  req.set_seed_count(2);
  req.set_idempotency_key("retry-me");
  NewEnsemble plan;
  ASSERT_TRUE(server::PlanEnsemble(req, &plan).ok());
  const auto a = db_->Submit(plan);
  const auto b = db_->Submit(plan);
  EXPECT_FALSE(a.existing);
  EXPECT_TRUE(b.existing);
  EXPECT_EQ(a.ensemble_id, b.ensemble_id);
  EXPECT_EQ(a.run_ids, b.run_ids);
  RunFilter f;
  EXPECT_EQ(db_->ListRuns(f).runs.size(), 2u);
}

// A run's seed is DeriveRunSeed(base, seed index): the same in a 3-seed and a 10-seed ensemble,
// whatever order the runs are leased in, and written into the resolved case the worker gets.
TEST_F(QueueDbTest, SeedsDependOnlyOnBaseSeedAndIndex) {
  const auto small = Submit(3);
  const auto large = Submit(10);
  std::map<std::int64_t, std::uint64_t> leased;  // run id -> seed of its lease
  // Lease the large ensemble's runs first by cancelling nothing but leasing everything, and
  // complete them in reverse order: seeds must not care.
  std::vector<LeaseGrant> grants;
  while (auto g = db_->Lease("w", 1, kLeaseMs)) grants.push_back(*g);
  ASSERT_EQ(grants.size(), 13u);
  for (auto it = grants.rbegin(); it != grants.rend(); ++it) {
    leased[it->run_id] = it->seed;
    std::string text;
    ASSERT_TRUE(server::LeaseCaseText(*it, &text).ok());
    EXPECT_NE(text.find("seed: " + std::to_string(it->seed)), std::string::npos);
  }
  for (std::uint32_t i = 0; i < 3; ++i) {
    const auto a = db_->GetRun(small.run_ids[i]);
    const auto b = db_->GetRun(large.run_ids[i]);
    EXPECT_EQ(a.seed, b.seed);
    EXPECT_EQ(a.seed, casespec::DeriveRunSeed(1, i));  // riser_demo has seed: 1
    EXPECT_EQ(a.case_sha256, b.case_sha256);
    EXPECT_EQ(leased[small.run_ids[i]], a.seed);
  }
}

// kill -9 while submitting: a child process submits ensembles of 5 runs in a loop and reports
// each one after Submit returned; it is killed at an arbitrary moment (very likely inside a
// transaction). Every reported ensemble must be intact after reopening, and no ensemble may be
// partial.
TEST_F(QueueDbTest, KillNineDuringSubmissionsLosesNothingAccepted) {
  db_.reset();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    try {
      QueueDb q(dir_.path() + "/q.db");
      riser::v1::SubmitEnsembleRequest req;
      req.set_case_textproto(CaseText("riser_demo"));
      req.set_seed_count(5);
      NewEnsemble plan;
      if (!server::PlanEnsemble(req, &plan).ok()) _exit(3);
      while (true) {
        const auto out = q.Submit(plan);
        const std::int64_t id = out.ensemble_id;
        if (write(fds[1], &id, sizeof id) != sizeof id) _exit(4);
      }
    } catch (...) {
      _exit(5);
    }
  }
  close(fds[1]);
  std::vector<std::int64_t> acked;
  std::int64_t id = 0;
  while (acked.size() < 20 && read(fds[0], &id, sizeof id) == sizeof id) acked.push_back(id);
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  while (read(fds[0], &id, sizeof id) == sizeof id) acked.push_back(id);
  close(fds[0]);
  ASSERT_GE(acked.size(), 20u);

  Open();
  for (const auto e : acked) EXPECT_EQ(db_->GetEnsemble(e).total, 5u) << "ens-" << e;
  // Every ensemble present is complete: the transaction was all or nothing.
  for (std::int64_t e = 1;; ++e) {
    try {
      EXPECT_EQ(db_->GetEnsemble(e).total, 5u) << "ens-" << e;
    } catch (const QueueError&) {
      break;
    }
  }
  SqliteDb raw(dir_.path() + "/q.db");
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(raw.handle(), "PRAGMA integrity_check", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "ok");
  sqlite3_finalize(st);
}

// A connection abandoned in the middle of a transaction (the process exits without COMMIT or
// ROLLBACK): the half-done change is gone and the earlier committed submission is intact.
TEST_F(QueueDbTest, AbandonedTransactionLeavesCommittedStateIntact) {
  const auto sub = Submit(2);
  db_.reset();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    SqliteDb raw(dir_.path() + "/q.db");
    raw.Exec("BEGIN IMMEDIATE");
    raw.Exec("UPDATE runs SET state = 5");
    raw.Exec("DELETE FROM attempts");
    _exit(0);  // no COMMIT, no destructors
  }
  int status = 0;
  waitpid(child, &status, 0);
  Open();
  for (const auto id : sub.run_ids) EXPECT_EQ(db_->GetRun(id).state, RunState::kQueued);
  EXPECT_TRUE(db_->Lease("w", 1, kLeaseMs));
}

// Readers on their own connections while the writer commits uploads: no SQLITE_BUSY, no error.
TEST_F(QueueDbTest, ConcurrentReadersNeverSeeBusy) {
  const auto sub = Submit(40);
  std::atomic<bool> done{false};
  std::atomic<int> errors{0}, reads{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 8; ++t) {
    readers.emplace_back([&] {
      while (!done) {
        try {
          MetricFilter f;
          f.ensemble_id = sub.ensemble_id;
          db_->QueryMetrics(f);
          db_->GetStats(sub.ensemble_id, "", "");
          db_->GetEnsemble(sub.ensemble_id);
          ++reads;
        } catch (const std::exception&) {
          ++errors;
        }
      }
    });
  }
  for (int k = 0; k < 40; ++k) {
    const auto l = db_->Lease("w", 1, kLeaseMs);
    db_->Heartbeat(l->run_id, l->lease_token, {}, kLeaseMs);
    db_->CompleteUpload(l->run_id, l->lease_token, Stage(l->run_id, std::to_string(k)),
                        {{"p", "m", 1.0 * k}, {"q", "m", 2.0 * k}});
  }
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(db_->GetEnsemble(sub.ensemble_id).succeeded, 40u);
}

TEST_F(QueueDbTest, MigrationsAreVersionedAndReopenIsANoOp) {
  Submit(1);
  Open();
  SqliteDb raw(dir_.path() + "/q.db");
  EXPECT_EQ(raw.SchemaVersion(), static_cast<int>(QueueDb::Migrations().size()));
  EXPECT_EQ(raw.JournalMode(), "wal");
  EXPECT_EQ(db_->GetEnsemble(1).total, 1u);
}

// A database written by schema version 1, which kept a run's sweep values as TSV in
// runs.sweep_values: opening it converts them into run_sweep_values rows, and the runs read back
// the same values in the same order, escapes ('\\', '\t', '\n' inside a field) undone.
TEST_F(QueueDbTest, VersionOneSweepValuesAreMigratedToRows) {
  db_.reset();
  const std::string path = dir_.path() + "/old.db";
  {
    SqliteDb raw(path);
    raw.Migrate({QueueDb::Migrations()[0]});  // the version-1 CREATE TABLE statements
    ASSERT_EQ(raw.SchemaVersion(), 1);
    raw.Exec(
        "INSERT INTO cases (id, sha256, name, text, created_ms) VALUES (1, 'abc', 'demo', 'x', 1);"
        "INSERT INTO ensembles (id, label, case_id, sweep_axes, seed_count, sweep_points, "
        "max_attempts, created_ms) VALUES (1, '', 1, '', 1, 2, 3, 1);"
        "INSERT INTO runs (id, ensemble_id, idx, sweep_point, seed_index, seed, sweep_values, "
        "case_text, case_sha256, state, max_attempts, created_ms) VALUES "
        "(1, 1, 0, 0, 0, 7, 'gas.inlet_velocity_m_s\t4.9\nlabel.note\ta\\tb\\nc\\\\d', 'x', 'h', "
        "1, 3, 1),"
        "(2, 1, 1, 1, 0, 8, '', 'x', 'h', 1, 3, 1);");
  }
  QueueDb q(path, [this] { return now_.load(); });
  const RunRecord r = q.GetRun(1);
  ASSERT_EQ(r.sweep.size(), 2u);
  EXPECT_EQ(r.sweep[0].path, "gas.inlet_velocity_m_s");
  EXPECT_EQ(r.sweep[0].value, "4.9");
  EXPECT_EQ(r.sweep[1].path, "label.note");
  EXPECT_EQ(r.sweep[1].value, "a\tb\nc\\d");
  EXPECT_TRUE(q.GetRun(2).sweep.empty());
  RunFilter f;
  f.limit = 10;
  const RunPage page = q.ListRuns(f);
  ASSERT_EQ(page.runs.size(), 2u);
  ASSERT_EQ(page.runs[0].sweep.size(), 2u);
  EXPECT_EQ(page.runs[0].sweep[1].value, "a\tb\nc\\d");
  SqliteDb raw(path);
  EXPECT_EQ(raw.SchemaVersion(), static_cast<int>(QueueDb::Migrations().size()));
  EXPECT_THROW(raw.Exec("SELECT sweep_values FROM runs"), SqliteError);  // the column is gone
}

// The text SQLite holds for runs.seed and its storage class, for run `id`.
std::pair<std::string, std::string> StoredSeed(SqliteDb& raw, std::int64_t id) {
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(raw.handle(), "SELECT seed, typeof(seed) FROM runs WHERE id = ?", -1,
                               &st, nullptr),
            SQLITE_OK);
  sqlite3_bind_int64(st, 1, id);
  std::pair<std::string, std::string> out;
  if (sqlite3_step(st) == SQLITE_ROW) {
    out.first = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    out.second = reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
  }
  sqlite3_finalize(st);
  return out;
}

// Seeds at and above 2^63 (a SplitMix64 seed is one half the time) are stored as their decimal
// digits, so the sqlite3 shell shows the seed itself, and read back exactly by every query.
TEST_F(QueueDbTest, SeedAboveTwoToTheSixtyThreeIsStoredAsItsDigits) {
  const std::uint64_t big = (std::uint64_t{1} << 63) + 5;  // 9223372036854775813
  const std::uint64_t top = ~std::uint64_t{0};             // 18446744073709551615
  riser::v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  req.mutable_seed_list()->add_seeds(big);
  req.mutable_seed_list()->add_seeds(top);
  NewEnsemble plan;
  ASSERT_TRUE(server::PlanEnsemble(req, &plan).ok());
  const auto sub = db_->Submit(plan);
  ASSERT_EQ(sub.run_ids.size(), 2u);
  EXPECT_EQ(db_->GetRun(sub.run_ids[0]).seed, big);
  EXPECT_EQ(db_->GetRun(sub.run_ids[1]).seed, top);
  const auto g = db_->Lease("w", 1, kLeaseMs);
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->seed, big);
  std::string text;
  ASSERT_TRUE(server::LeaseCaseText(*g, &text).ok());
  EXPECT_NE(text.find("seed: 9223372036854775813"), std::string::npos);
  RunFilter f;
  f.limit = 10;
  const RunPage page = db_->ListRuns(f);
  ASSERT_EQ(page.runs.size(), 2u);
  EXPECT_EQ(page.runs[1].seed, top);
  SqliteDb raw(dir_.path() + "/q.db");
  EXPECT_EQ(StoredSeed(raw, sub.run_ids[0]),
            (std::pair<std::string, std::string>{"9223372036854775813", "text"}));
  EXPECT_EQ(StoredSeed(raw, sub.run_ids[1]).first, "18446744073709551615");
}

// A version-2 database kept a seed above 2^63 as the negative int64 with its bits: the migration
// rewrites it as the unsigned digits (-7995527694508729151 is 2^64 - 10451216379200822465).
TEST_F(QueueDbTest, VersionTwoNegativeSeedsBecomeTheirUnsignedDigits) {
  db_.reset();
  const std::string path = dir_.path() + "/v2.db";
  {
    SqliteDb raw(path);
    raw.Migrate({QueueDb::Migrations()[0], QueueDb::Migrations()[1]});
    ASSERT_EQ(raw.SchemaVersion(), 2);
    raw.Exec(
        "INSERT INTO cases (id, sha256, name, text, created_ms) VALUES (1, 'abc', 'demo', 'x', 1);"
        "INSERT INTO ensembles (id, label, case_id, sweep_axes, seed_count, sweep_points, "
        "max_attempts, created_ms) VALUES (1, '', 1, '', 2, 1, 3, 1);"
        "INSERT INTO runs (id, ensemble_id, idx, sweep_point, seed_index, seed, case_text, "
        "case_sha256, state, max_attempts, created_ms) VALUES "
        "(1, 1, 0, 0, 0, -7995527694508729151, 'x', 'h', 1, 3, 1),"
        "(2, 1, 1, 0, 1, 7, 'x', 'h', 1, 3, 1);");
  }
  QueueDb q(path, [this] { return now_.load(); });
  EXPECT_EQ(q.GetRun(1).seed, 10451216379200822465ull);
  EXPECT_EQ(q.GetRun(2).seed, 7u);
  SqliteDb raw(path);
  EXPECT_EQ(raw.SchemaVersion(), static_cast<int>(QueueDb::Migrations().size()));
  EXPECT_EQ(StoredSeed(raw, 1),
            (std::pair<std::string, std::string>{"10451216379200822465", "text"}));
  EXPECT_EQ(StoredSeed(raw, 2).first, "7");
  // The column refuses anything but digits.
  EXPECT_THROW(raw.Exec("UPDATE runs SET seed = '-1' WHERE id = 2"), SqliteError);
}

// The resolved texts of a submission as schema version 2 stored them, one per run: the case
// read and overridden in memory, then each sweep value applied to that message and the seed set
// (what PlanEnsemble did before the text was rebuilt from the stored case).
struct OldRun {
  std::uint32_t sweep_point, seed_index;
  std::uint64_t seed;
  std::vector<SweepValue> sweep;
  std::string text;
};
std::vector<OldRun> VersionTwoRuns(const riser::v1::SubmitEnsembleRequest& req,
                                   riser::v1::Case* base) {
  EXPECT_TRUE(server::ResolveCase(nullptr, &req.case_textproto(), req.overrides(), base).ok());
  std::vector<SweepAxis> axes;
  for (const auto& a : req.sweep())
    axes.push_back({a.path(), {a.values().begin(), a.values().end()}});
  std::uint32_t points = 1;
  for (const auto& a : axes) points *= static_cast<std::uint32_t>(a.values.size());
  std::vector<OldRun> runs;
  for (std::uint32_t k = 0; k < points; ++k) {
    riser::v1::Case c = *base;
    const auto values = server::SweepPointValues(axes, k);
    for (const auto& v : values)
      EXPECT_TRUE(casespec::ApplyOverride(c, v.path + "=" + v.value).empty());
    for (std::uint32_t i = 0; i < req.seed_count(); ++i) {
      riser::v1::Case r = c;
      r.set_seed(casespec::DeriveRunSeed(base->seed(), i));
      runs.push_back({k, i, r.seed(), values, casespec::CanonicalText(r)});
    }
  }
  return runs;
}

// A database at schema version 2 (one resolved text per run) opens at version 3: every text moves
// to run_case_texts byte for byte and the runs lease exactly those texts. The same submission
// made afterwards stores no text per run, yet its runs lease byte-identical texts with the same
// hashes, rebuilt from the ensemble's case, the sweep values and the seeds.
TEST_F(QueueDbTest, VersionTwoRunsLeaseTheirStoredTextAndNewRunsTheSameBytes) {
  db_.reset();
  riser::v1::SubmitEnsembleRequest req;
  req.set_case_textproto(CaseText("riser_demo"));
  req.add_overrides("description=overridden, then swept");
  req.set_seed_count(2);
  auto* ax = req.add_sweep();
  ax->set_path("parcels.inlet_velocity_m_s");
  ax->add_values("0.7");
  ax->add_values("1.3e-1");
  riser::v1::Case base;
  const std::vector<OldRun> old = VersionTwoRuns(req, &base);
  ASSERT_EQ(old.size(), 4u);
  const std::string path = dir_.path() + "/v2.db";
  {
    SqliteDb raw(path);
    raw.Migrate({QueueDb::Migrations()[0], QueueDb::Migrations()[1]});
    ASSERT_EQ(raw.SchemaVersion(), 2);
    StatementCache st(raw);
    st.Prepare("INSERT INTO cases (id, sha256, name, text, created_ms) VALUES (1, ?, ?, ?, 1)")
        .BindAll(casespec::CaseSha256(base), base.name(), casespec::CanonicalText(base))
        .Run();
    st.Prepare(
          "INSERT INTO ensembles (id, label, case_id, sweep_axes, seed_count, sweep_points, "
          "max_attempts, created_ms) VALUES (1, '', 1, ?, 2, 2, 3, 1)")
        .BindAll(std::string("parcels.inlet_velocity_m_s\t0.7\t1.3e-1"))
        .Run();
    for (std::size_t k = 0; k < old.size(); ++k) {
      st.Prepare(
            "INSERT INTO runs (id, ensemble_id, idx, sweep_point, seed_index, seed, case_text, "
            "case_sha256, state, max_attempts, created_ms) VALUES (?, 1, ?, ?, ?, ?, ?, ?, ?, 3, "
            "1)")
          .BindAll(static_cast<std::int64_t>(k + 1), static_cast<std::int64_t>(k),
                   old[k].sweep_point, old[k].seed_index, static_cast<std::int64_t>(old[k].seed),
                   old[k].text, server::Sha256Hex(old[k].text), RunState::kQueued)
          .Run();
      st.Prepare("INSERT INTO run_sweep_values (run_id, ord, path, value) VALUES (?, 0, ?, ?)")
          .BindAll(static_cast<std::int64_t>(k + 1), old[k].sweep[0].path, old[k].sweep[0].value)
          .Run();
    }
  }
  QueueDb q(path, [this] { return now_.load(); });
  for (const auto& o : old) {
    const auto g = q.Lease("w", 1, kLeaseMs);
    ASSERT_TRUE(g.has_value());
    EXPECT_EQ(g->case_text, o.text);  // stored verbatim by the migration
    std::string text;
    ASSERT_TRUE(server::LeaseCaseText(*g, &text).ok());
    EXPECT_EQ(text, o.text);
  }
  {
    SqliteDb raw(path);
    EXPECT_EQ(raw.SchemaVersion(), static_cast<int>(QueueDb::Migrations().size()));
    EXPECT_THROW(raw.Exec("SELECT case_text FROM runs"), SqliteError);  // the column is gone
  }

  NewEnsemble plan;
  const auto planned = server::PlanEnsemble(req, &plan);
  ASSERT_TRUE(planned.ok()) << planned.error_message();
  const auto sub = q.Submit(plan);
  ASSERT_EQ(sub.run_ids.size(), old.size());
  for (std::size_t k = 0; k < old.size(); ++k) {
    const auto g = q.Lease("w", 1, kLeaseMs);
    ASSERT_TRUE(g.has_value());
    EXPECT_EQ(g->run_id, sub.run_ids[k]);
    EXPECT_TRUE(g->case_text.empty());  // nothing stored per run: rebuilt
    std::string text;
    const auto st = server::LeaseCaseText(*g, &text);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(text, old[k].text) << "run index " << k;
    EXPECT_EQ(q.GetRun(g->run_id).case_sha256, server::Sha256Hex(old[k].text));
  }
}

// A lease whose rebuilt text does not hash to the run's case_sha256 is refused (INTERNAL), so a
// worker never runs a case other than the one submitted.
TEST_F(QueueDbTest, LeaseCaseTextRefusesATextThatDoesNotHashToTheRunsCase) {
  Submit(1);
  auto g = db_->Lease("w", 1, kLeaseMs);
  ASSERT_TRUE(g.has_value());
  std::string text;
  ASSERT_TRUE(server::LeaseCaseText(*g, &text).ok());
  g->seed += 1;
  const auto st = server::LeaseCaseText(*g, &text);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INTERNAL);
  EXPECT_NE(st.error_message().find(g->case_sha256), std::string::npos) << st.error_message();
}

}  // namespace
}  // namespace riser::store
