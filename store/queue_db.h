// The durable run queue of riser-server: cases, ensembles, runs with their state machine and
// leases, attempts, metric rows, checkpoints and ensemble statistics, in one SQLite database (WAL).
//
// Every state change is one BEGIN IMMEDIATE transaction on the single writer connection (guarded
// by a mutex, so writers in this process never contend inside SQLite); reads go through a pool of
// reader connections that see the last committed snapshot and never block the writer. SQLITE_BUSY
// (another process, WAL recovery) is absorbed by the busy timeout and, beyond it, by retrying the
// whole transaction, so it never reaches a caller. docs/service.md has the schema, the state
// machine and the crash-safety argument.
//
// The queue knows nothing of protobuf or gRPC: the server translates. Ids are the SQLite row ids;
// the service shows them as "ens-<n>" and "run-<n>".
#pragma once

#include <sqlite3.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "store/sqlite_db.h"

namespace riser::store {

namespace detail {
struct Ops;  // the transaction steps (queue_db.cpp)
}  // namespace detail

// Run states, numbered as riser.v1.RunState (stored as these integers).
enum class RunState : int {
  kQueued = 1,
  kLeased = 2,
  kRunning = 3,
  kSucceeded = 4,
  kFailed = 5,
  kCancelled = 6,
};
const char* RunStateName(RunState s);  // "QUEUED", ...
inline bool IsTerminal(RunState s) { return static_cast<int>(s) >= 4; }

// A refused queue operation: what the service maps to a gRPC status.
class QueueError : public std::runtime_error {
 public:
  enum class Kind {
    kNotFound,            // unknown run or ensemble id
    kLeaseLost,           // token does not match the current lease, the lease expired, or cancelled
    kFailedPrecondition,  // e.g. cancelling a finished run, no checkpoint stored
    kInvalidArgument,     // e.g. duplicate metric rows
  };
  QueueError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// One value of a sweep axis as applied to a run.
struct SweepValue {
  std::string path;
  std::string value;
};

struct SweepAxis {
  std::string path;
  std::vector<std::string> values;
};

// What the server worked out for a submission (validated, expanded); the queue stores it as is.
struct NewRun {
  std::uint32_t sweep_point = 0;
  std::uint32_t seed_index = 0;
  std::uint64_t seed = 0;
  std::vector<SweepValue> sweep;  // the axis values of this run's sweep point
  // SHA-256 of the run's resolved case (the ensemble's case, the sweep values, the seed), whose
  // text is not stored: the server rebuilds it when the run is leased (LeaseGrant).
  std::string case_sha256;
};

struct NewEnsemble {
  std::string label;
  std::string case_name;
  std::string case_text;    // the submitted case after the overrides, canonical text
  std::string case_sha256;  // its SHA-256
  std::vector<SweepAxis> sweep;
  std::uint32_t seed_count = 0;
  std::uint32_t sweep_points = 1;
  std::uint32_t max_attempts = 3;
  std::string idempotency_key;  // empty: none
  std::vector<NewRun> runs;     // index order: sweep point major, seed index minor
};

struct SubmitOutcome {
  std::int64_t ensemble_id = 0;
  std::vector<std::int64_t> run_ids;  // in run index order
  std::string case_sha256;
  bool existing = false;  // the idempotency key matched an earlier submission
};

struct Progress {
  double sim_time_s = 0;
  double end_time_s = 0;
  std::uint64_t step = 0;
  double steps_per_s = 0;
  double eta_s = 0;
  std::int64_t updated_ms = 0;
};

struct AttemptRecord {
  std::uint32_t number = 0;  // 1, 2, ... in the order the attempts started
  std::string worker_id;
  std::int64_t started_ms = 0;
  std::int64_t ended_ms = 0;  // 0 while it runs
  std::string outcome;        // "succeeded", "lease expired", "released", "cancelled", a reason
};

struct RunRecord {
  std::int64_t id = 0;
  std::int64_t ensemble_id = 0;
  std::uint32_t index = 0;
  std::uint32_t sweep_point = 0;
  std::uint32_t seed_index = 0;
  std::uint64_t seed = 0;
  std::vector<SweepValue> sweep;
  RunState state = RunState::kQueued;
  std::uint32_t attempts_used = 0;
  std::uint32_t max_attempts = 0;
  std::string worker_id;
  std::int64_t lease_expires_ms = 0;
  Progress progress;
  std::vector<AttemptRecord> attempts;
  std::int64_t created_ms = 0;
  std::int64_t finished_ms = 0;
  std::string error;
  std::string case_sha256;
  std::string result_path;  // absolute path of the stored result (SUCCEEDED)
  std::uint64_t result_bytes = 0;
  std::string result_sha256;
  bool cancel_requested = false;
  bool has_checkpoint = false;
};

struct EnsembleRecord {
  std::int64_t id = 0;
  std::string label;
  std::string case_name;
  std::string case_sha256;
  std::string case_text;
  std::vector<SweepAxis> sweep;
  std::uint32_t seed_count = 0;
  std::uint32_t sweep_points = 0;
  std::uint32_t max_attempts = 0;
  std::int64_t created_ms = 0;
  std::uint32_t queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0, total = 0;
};

struct LeaseGrant {
  std::int64_t run_id = 0;
  std::string lease_token;  // 32 hex digits from OpenSSL RAND_bytes
  std::int64_t expires_ms = 0;
  std::uint32_t attempt = 0;  // the attempt record's number
  std::uint64_t seed = 0;
  bool has_checkpoint = false;
  // The run's resolved case is the ensemble's case text with the run's sweep values and seed
  // applied (the server rebuilds it), whose SHA-256 is case_sha256. Runs stored before schema
  // version 3 carry their text verbatim in case_text instead (empty otherwise).
  std::string case_text;
  std::string ensemble_case_text;
  std::vector<SweepValue> sweep;
  std::string case_sha256;
};

struct HeartbeatOutcome {
  std::int64_t expires_ms = 0;
  bool cancel = false;  // the run was cancelled: the worker must stop and not upload
};

// One metric of one run: probe empty for run-level metrics.
struct MetricValue {
  std::string probe;
  std::string metric;
  double value = 0;
};

struct MetricRowRecord {
  std::int64_t run_id = 0;
  std::int64_t ensemble_id = 0;
  std::uint32_t sweep_point = 0;
  std::uint64_t seed = 0;
  std::string probe;
  std::string metric;
  double value = 0;
};

struct MetricFilter {
  std::int64_t ensemble_id = 0;  // 0: any
  std::int64_t run_id = 0;       // 0: any
  std::string probe;             // empty: any (run-level metrics have probe "")
  bool has_probe = false;        // probe filter given (so "" can select run-level metrics)
  std::string metric;            // empty: any
  std::optional<std::uint32_t> sweep_point;
  std::int64_t after = 0;  // paging: rows after this cursor (from the previous page)
  std::uint32_t limit = 1000;
};

struct MetricPage {
  std::vector<MetricRowRecord> rows;
  std::int64_t next = 0;  // cursor for the next page; 0 on the last page
};

struct StatRecord {
  std::uint32_t sweep_point = 0;
  std::string probe;
  std::string metric;
  std::uint32_t n = 0;
  double mean = 0;
  double stddev = 0;
  double ci95_low = 0;
  double ci95_high = 0;
};

struct RunFilter {
  std::int64_t ensemble_id = 0;  // 0: any
  std::uint32_t state_mask = 0;  // bit s set: state s selected; 0: any
  std::int64_t after_id = 0;     // paging
  std::uint32_t limit = 100;
};

struct RunPage {
  std::vector<RunRecord> runs;
  std::int64_t next = 0;  // last id of this page when more follow; 0 on the last page
};

// A stored file (result or checkpoint) that a transaction moves into place: written and fsynced
// as `part_path`, renamed to `final_path` inside the transaction after the lease is checked.
struct StagedFile {
  std::string part_path;
  std::string final_path;
  std::uint64_t bytes = 0;
  std::string sha256;
};

struct UploadOutcome {
  RunRecord run;
  bool duplicate = false;
};

// A succeeded run's result file, for the ensemble averager.
struct ResultFile {
  std::int64_t run_id = 0;
  std::string path;
};

// The runs of one sweep point as the ensemble averager needs them, read in one snapshot.
struct SweepPointResults {
  std::vector<ResultFile> succeeded;  // by run id
  std::int64_t first_unfinished = 0;  // smallest id of a QUEUED, LEASED or RUNNING run; 0: none
};

class QueueDb {
 public:
  using Clock = std::function<std::int64_t()>;  // Unix milliseconds

  // Opens (creating and migrating) the database file; `now_ms` defaults to the system clock.
  explicit QueueDb(const std::string& path, Clock now_ms = {});
  ~QueueDb();
  QueueDb(const QueueDb&) = delete;
  QueueDb& operator=(const QueueDb&) = delete;

  // The schema migrations of the service database (version 1, 2, ...).
  static const std::vector<Migration>& Migrations();

  std::int64_t NowMs() const { return now_ms_(); }

  // ---- clients
  // Stores the case, the ensemble and its runs (QUEUED) in one transaction; with an idempotency
  // key seen before, returns the earlier ensemble (existing = true) and stores nothing.
  SubmitOutcome Submit(const NewEnsemble& e);
  RunRecord GetRun(std::int64_t run_id);
  EnsembleRecord GetEnsemble(std::int64_t ensemble_id);
  RunPage ListRuns(const RunFilter& f);
  // QUEUED -> CANCELLED; LEASED/RUNNING -> CANCELLED with cancel_requested (the worker learns it
  // from its next heartbeat, whose token still matches); finished: kFailedPrecondition.
  RunRecord CancelRun(std::int64_t run_id);
  // Cancels every unfinished run of the ensemble in one transaction.
  EnsembleRecord CancelEnsemble(std::int64_t ensemble_id);
  MetricPage QueryMetrics(const MetricFilter& f);
  std::vector<StatRecord> GetStats(std::int64_t ensemble_id, const std::string& probe,
                                   const std::string& metric);
  // Result files of the succeeded runs of one sweep point, by run id, and its first unfinished
  // run, in one read transaction.
  SweepPointResults SweepPointRuns(std::int64_t ensemble_id, std::uint32_t sweep_point);
  // (ensemble, sweep point) pairs with at least one succeeded run.
  std::vector<std::pair<std::int64_t, std::uint32_t>> SweepPointsWithResults();

  // ---- workers
  // Leases the oldest QUEUED run: LEASED, a fresh token, expiry now + lease_ms, attempts_used + 1,
  // a new attempt record. Empty when nothing is queued.
  std::optional<LeaseGrant> Lease(const std::string& worker_id, std::uint32_t threads,
                                  std::int64_t lease_ms);
  // Renews the lease (now + lease_ms), stores the progress, LEASED -> RUNNING. A cancelled run
  // whose token matches answers cancel = true. Wrong token or expired lease: kLeaseLost (an expired
  // lease is reaped in the same transaction).
  HeartbeatOutcome Heartbeat(std::int64_t run_id, const std::string& token, const Progress& p,
                             std::int64_t lease_ms);
  // Throws kLeaseLost unless `token` holds a live lease of the run (fails fast before a release
  // streams its checkpoint).
  void CheckLease(std::int64_t run_id, const std::string& token);
  // Checks the lease without changing anything (fails fast before an upload streams its bytes).
  // Returns true when the run already SUCCEEDED by this token with this SHA-256 (a duplicate).
  bool CheckUpload(std::int64_t run_id, const std::string& token, const std::string& sha256);
  // In one transaction: checks the lease, renames the staged result into place, marks the run
  // SUCCEEDED with its metrics and recomputes the statistics of its sweep point. A duplicate (same
  // token and SHA-256 after success) changes nothing.
  UploadOutcome CompleteUpload(std::int64_t run_id, const std::string& token,
                               const StagedFile& file, const std::vector<MetricValue>& metrics);
  // Ends the attempt with `reason`; retryable with attempts left: QUEUED, else FAILED with the
  // reason of every attempt in `error`.
  RunRecord FailRun(std::int64_t run_id, const std::string& token, const std::string& reason,
                    bool retryable);
  // Gives the lease back: the attempt ends "released" and does not count, the run is QUEUED again,
  // with the staged checkpoint (if any) moved into place and recorded.
  RunRecord ReleaseRun(std::int64_t run_id, const std::string& token,
                       const std::optional<StagedFile>& checkpoint, const Progress& p);
  // The checkpoint of a run, for the holder of its current lease.
  StagedFile Checkpoint(std::int64_t run_id, const std::string& token);
  // Requeues (or fails, when the attempts are spent) every run whose lease expired; returns how
  // many.
  int ReapExpired();

  // ---- change notification (WatchRun, LeaseRun long polls)
  // A counter bumped after every committed change.
  std::uint64_t ChangeSeq();
  // Waits until ChangeSeq() != seen or the deadline (steady clock) passes; returns the new value.
  std::uint64_t WaitForChange(std::uint64_t seen, std::chrono::steady_clock::time_point deadline);
  // Wakes every waiter (shutdown).
  void WakeAll();

 private:
  friend struct detail::Ops;
  class Conn;
  struct ReaderLease;
  // Runs fn in one BEGIN IMMEDIATE transaction on the writer connection, retrying on SQLITE_BUSY;
  // bumps the change counter after a commit when fn returns true.
  template <typename Fn>
  auto Write(Fn&& fn) -> decltype(fn(std::declval<Conn&>()));
  template <typename Fn>
  auto Read(Fn&& fn) -> decltype(fn(std::declval<Conn&>()));
  void NotifyChange();

  std::string path_;
  Clock now_ms_;
  std::unique_ptr<Conn> writer_;
  std::mutex writer_mu_;
  std::mutex readers_mu_;
  std::vector<std::unique_ptr<Conn>> idle_readers_;
  std::mutex change_mu_;
  std::condition_variable change_cv_;
  std::uint64_t change_seq_ = 0;
};

}  // namespace riser::store
