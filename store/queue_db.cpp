#include "store/queue_db.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <thread>
#include <type_traits>

#include "analysis/statistics.h"
#include "store/run_ids.h"

namespace riser::store {

namespace {

constexpr int kBusyRetries = 50;  // whole-transaction retries after the busy timeout (10 s each)

bool IsBusy(int code) {
  const int primary = code & 0xff;
  return primary == SQLITE_BUSY || primary == SQLITE_LOCKED;
}

std::int64_t SystemNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Lists of strings stored in one TEXT column (ensembles.sweep_axes, and runs.sweep_values before
// schema version 2): records separated by '\n', fields by '\t', with '\\', '\n' and '\t' escaped
// inside fields.
std::string Escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else {
      out += c;
    }
  }
  return out;
}

std::vector<std::vector<std::string>> SplitRecords(const std::string& text) {
  std::vector<std::vector<std::string>> records;
  if (text.empty()) return records;
  records.emplace_back(1);
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\\' && i + 1 < text.size()) {
      const char n = text[++i];
      records.back().back() += n == 'n' ? '\n' : n == 't' ? '\t' : n;
    } else if (c == '\t') {
      records.back().emplace_back();
    } else if (c == '\n') {
      records.emplace_back(1);
    } else {
      records.back().back() += c;
    }
  }
  return records;
}

// The TEXT layout of runs.sweep_values up to schema version 1: one "path<TAB>value" per line.
// Read only by the migration that moves the values into run_sweep_values.
std::vector<SweepValue> DecodeSweepValues(const std::string& text) {
  std::vector<SweepValue> out;
  for (auto& r : SplitRecords(text)) {
    out.push_back({r[0], r.size() > 1 ? r[1] : ""});
  }
  return out;
}

std::string EncodeAxes(const std::vector<SweepAxis>& axes) {
  std::string out;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    if (i) out += '\n';
    out += Escape(axes[i].path);
    for (const auto& v : axes[i].values) out += '\t' + Escape(v);
  }
  return out;
}

std::vector<SweepAxis> DecodeAxes(const std::string& text) {
  std::vector<SweepAxis> out;
  for (auto& r : SplitRecords(text)) {
    SweepAxis a;
    a.path = r[0];
    a.values.assign(r.begin() + 1, r.end());
    out.push_back(std::move(a));
  }
  return out;
}

std::string RandomToken() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof bytes) != 1) {
    throw std::runtime_error("RAND_bytes failed: cannot make a lease token");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (const unsigned char b : bytes) {
    out += kHex[b >> 4];
    out += kHex[b & 15];
  }
  return out;
}

bool SameToken(const std::string& a, const std::string& b) {
  return a.size() == b.size() && !a.empty() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

// Renames a staged file into place and makes the rename durable (fsync of the directory).
void MoveIntoPlace(const StagedFile& f) {
  namespace fs = std::filesystem;
  if (fs::exists(f.part_path)) {
    std::error_code ec;
    fs::rename(f.part_path, f.final_path, ec);
    if (ec) {
      throw std::runtime_error("cannot rename " + f.part_path + " to " + f.final_path + ": " +
                               ec.message());
    }
  } else if (!fs::exists(f.final_path)) {
    throw std::runtime_error("staged file " + f.part_path + " is missing");
  }
  const std::string dir = fs::path(f.final_path).parent_path().string();
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

const char* RunStateName(RunState s) {
  switch (s) {
    case RunState::kQueued:
      return "QUEUED";
    case RunState::kLeased:
      return "LEASED";
    case RunState::kRunning:
      return "RUNNING";
    case RunState::kSucceeded:
      return "SUCCEEDED";
    case RunState::kFailed:
      return "FAILED";
    case RunState::kCancelled:
      return "CANCELLED";
  }
  return "UNSPECIFIED";
}

// ---------------------------------------------------------------- connections

// One SQLite connection with its cache of prepared statements.
class QueueDb::Conn {
 public:
  explicit Conn(const std::string& path) : db(path), statements(db) {}
  Stmt Prepare(const std::string& sql) { return statements.Prepare(sql); }
  std::int64_t LastId() { return sqlite3_last_insert_rowid(db.handle()); }

  SqliteDb db;
  StatementCache statements;
};

// ---------------------------------------------------------------- schema

namespace {

// The sweep values of run `run_id`, one row each in their order; `db` is a connection or a
// StatementCache (anything with Prepare).
template <typename Db>
void InsertSweepValues(Db& db, std::int64_t run_id, const std::vector<SweepValue>& values) {
  for (std::size_t k = 0; k < values.size(); ++k) {
    db.Prepare("INSERT INTO run_sweep_values (run_id, ord, path, value) VALUES (?, ?, ?, ?)")
        .BindAll(run_id, k, values[k].path, values[k].value)
        .Run();
  }
}

// Migration 2: every run's TSV sweep_values into run_sweep_values, then the column goes.
void MoveSweepValuesToRows(SqliteDb& db) {
  {
    StatementCache statements(db);
    std::vector<std::pair<std::int64_t, std::string>> runs;
    {
      auto q = statements.Prepare("SELECT id, sweep_values FROM runs ORDER BY id");
      while (q.Step()) runs.emplace_back(q.Int(0), q.Text(1));
    }
    for (const auto& [id, text] : runs) InsertSweepValues(statements, id, DecodeSweepValues(text));
  }  // every statement finalized before the table changes
  db.Exec("ALTER TABLE runs DROP COLUMN sweep_values");
}

}  // namespace

namespace {

// Version 1: the queue, its runs (sweep values as TSV in runs.sweep_values), attempts, metrics,
// checkpoints and ensemble statistics.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE cases (
  id INTEGER PRIMARY KEY,
  sha256 TEXT NOT NULL UNIQUE,           -- SHA-256 of the canonical text
  name TEXT NOT NULL,
  text TEXT NOT NULL,                    -- canonical protobuf text format
  created_ms INTEGER NOT NULL
);
CREATE TABLE ensembles (
  id INTEGER PRIMARY KEY,
  label TEXT NOT NULL,
  case_id INTEGER NOT NULL REFERENCES cases(id),
  sweep_axes TEXT NOT NULL,              -- one axis per line: path, then values, tab-separated
  seed_count INTEGER NOT NULL,
  sweep_points INTEGER NOT NULL,
  max_attempts INTEGER NOT NULL,
  idempotency_key TEXT UNIQUE,           -- NULL when the client gave none
  created_ms INTEGER NOT NULL
);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY,
  ensemble_id INTEGER NOT NULL REFERENCES ensembles(id),
  idx INTEGER NOT NULL,                  -- sweep_point * seed_count + seed_index
  sweep_point INTEGER NOT NULL,
  seed_index INTEGER NOT NULL,
  seed INTEGER NOT NULL,                 -- uint64 as its int64 bits (decimal text from v4)
  sweep_values TEXT NOT NULL,            -- one "path<TAB>value" per line
  case_text TEXT NOT NULL,               -- resolved case: overrides, sweep and seed applied
  case_sha256 TEXT NOT NULL,
  state INTEGER NOT NULL,                -- riser.v1.RunState numbers
  attempts_used INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL,
  worker_id TEXT NOT NULL DEFAULT '',
  threads INTEGER NOT NULL DEFAULT 0,
  lease_token TEXT,                      -- current (or last, after success/cancel) lease
  lease_expires_ms INTEGER NOT NULL DEFAULT 0,
  p_sim_time_s REAL NOT NULL DEFAULT 0,
  p_end_time_s REAL NOT NULL DEFAULT 0,
  p_step INTEGER NOT NULL DEFAULT 0,
  p_steps_per_s REAL NOT NULL DEFAULT 0,
  p_eta_s REAL NOT NULL DEFAULT 0,
  p_updated_ms INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '',
  result_path TEXT,
  result_bytes INTEGER NOT NULL DEFAULT 0,
  result_sha256 TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  finished_ms INTEGER NOT NULL DEFAULT 0,
  UNIQUE (ensemble_id, idx)
);
CREATE INDEX runs_by_state ON runs(state, id);
CREATE TABLE attempts (
  run_id INTEGER NOT NULL REFERENCES runs(id),
  number INTEGER NOT NULL,
  worker_id TEXT NOT NULL,
  started_ms INTEGER NOT NULL,
  ended_ms INTEGER NOT NULL DEFAULT 0,
  outcome TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (run_id, number)
);
-- The primary key's index serves lookups by run.
CREATE TABLE metrics (
  run_id INTEGER NOT NULL REFERENCES runs(id),
  probe TEXT NOT NULL,                   -- '' for run-level metrics
  metric TEXT NOT NULL,
  value REAL NOT NULL,
  PRIMARY KEY (run_id, probe, metric)
);
CREATE INDEX metrics_by_probe_metric ON metrics(probe, metric);
CREATE TABLE checkpoints (
  run_id INTEGER PRIMARY KEY REFERENCES runs(id),
  path TEXT NOT NULL,
  bytes INTEGER NOT NULL,
  sha256 TEXT NOT NULL,
  created_ms INTEGER NOT NULL
);
CREATE TABLE ensemble_stats (
  ensemble_id INTEGER NOT NULL REFERENCES ensembles(id),
  sweep_point INTEGER NOT NULL,
  probe TEXT NOT NULL,
  metric TEXT NOT NULL,
  n INTEGER NOT NULL,
  mean REAL NOT NULL,
  stddev REAL NOT NULL,
  ci95_low REAL NOT NULL,
  ci95_high REAL NOT NULL,
  PRIMARY KEY (ensemble_id, sweep_point, probe, metric)
);
)sql";

// Version 2: a run's sweep values as rows (MoveSweepValuesToRows fills them and drops the column).
constexpr const char* kSchemaV2 = R"sql(
CREATE TABLE run_sweep_values (
  run_id INTEGER NOT NULL REFERENCES runs(id),
  ord INTEGER NOT NULL,                  -- position of the field in the run's sweep: 0, 1, ...
  path TEXT NOT NULL,                    -- the swept field, e.g. gas.inlet_velocity_m_s
  value TEXT NOT NULL,                   -- its value at the run's sweep point, as submitted
  PRIMARY KEY (run_id, ord)
);
)sql";

// Version 3: the resolved case text is no longer stored per run (the server rebuilds it from the
// ensemble's case, the run's sweep values and its seed). The runs already stored keep their text,
// byte for byte, in run_case_texts, which later submissions never write.
constexpr const char* kSchemaV3 = R"sql(
CREATE TABLE run_case_texts (
  run_id INTEGER PRIMARY KEY REFERENCES runs(id),
  text TEXT NOT NULL                     -- the resolved case as stored by schema version 2
);
INSERT INTO run_case_texts (run_id, text) SELECT id, case_text FROM runs ORDER BY id;
ALTER TABLE runs DROP COLUMN case_text;
)sql";

// Version 4: runs.seed holds the seed's decimal digits, so every reader of the database (the
// sqlite3 shell included) sees the unsigned 64-bit seed itself; SQLite's integers are signed, and
// version 3 and before stored a seed at or above 2^63 as the negative int64 with its bits.
constexpr const char* kSchemaV4 = R"sql(
ALTER TABLE runs ADD COLUMN seed_decimal TEXT NOT NULL DEFAULT '0'
  CHECK (seed_decimal <> '' AND seed_decimal NOT GLOB '*[^0-9]*');
UPDATE runs SET seed_decimal = printf('%llu', seed);
ALTER TABLE runs DROP COLUMN seed;
ALTER TABLE runs RENAME COLUMN seed_decimal TO seed;
)sql";

}  // namespace

const std::vector<Migration>& QueueDb::Migrations() {
  static const std::vector<Migration> kMigrations = {
      {1, kSchemaV1},
      {2, kSchemaV2, MoveSweepValuesToRows},
      {3, kSchemaV3},
      {4, kSchemaV4},
  };
  return kMigrations;
}

// ---------------------------------------------------------------- plumbing

QueueDb::QueueDb(const std::string& path, Clock now_ms)
    : path_(path), now_ms_(now_ms ? std::move(now_ms) : Clock(SystemNowMs)) {
  if (path == ":memory:") {
    throw std::invalid_argument(
        "QueueDb needs a database file (readers use their own connections)");
  }
  writer_ = std::make_unique<Conn>(path);
  writer_->db.Migrate(Migrations());
}

QueueDb::~QueueDb() = default;

struct QueueDb::ReaderLease {
  QueueDb* q;
  std::unique_ptr<Conn> conn;
  explicit ReaderLease(QueueDb* queue) : q(queue) {
    {
      std::lock_guard<std::mutex> lock(q->readers_mu_);
      if (!q->idle_readers_.empty()) {
        conn = std::move(q->idle_readers_.back());
        q->idle_readers_.pop_back();
      }
    }
    if (!conn) conn = std::make_unique<Conn>(q->path_);
  }
  ~ReaderLease() {
    std::lock_guard<std::mutex> lock(q->readers_mu_);
    q->idle_readers_.push_back(std::move(conn));
  }
};

namespace {
void RollbackIfOpen(sqlite3* db) {
  if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
}
void BackOff(int attempt) {
  std::this_thread::sleep_for(std::chrono::milliseconds(std::min(5 + 10 * attempt, 200)));
}
}  // namespace

template <typename Fn>
auto QueueDb::Write(Fn&& fn) -> decltype(fn(std::declval<Conn&>())) {
  using R = decltype(fn(std::declval<Conn&>()));
  std::lock_guard<std::mutex> lock(writer_mu_);
  sqlite3* h = writer_->db.handle();
  for (int attempt = 0;; ++attempt) {
    const auto before = sqlite3_total_changes64(h);
    try {
      if constexpr (std::is_void_v<R>) {
        writer_->db.Transaction([&] { fn(*writer_); });
        if (sqlite3_total_changes64(h) != before) NotifyChange();
        return;
      } else {
        std::optional<R> r;
        writer_->db.Transaction([&] { r.emplace(fn(*writer_)); });
        if (sqlite3_total_changes64(h) != before) NotifyChange();
        return std::move(*r);
      }
    } catch (const SqliteError& e) {
      RollbackIfOpen(h);
      if (!IsBusy(e.code()) || attempt >= kBusyRetries) throw;
    } catch (...) {
      RollbackIfOpen(h);
      throw;
    }
    BackOff(attempt);
  }
}

template <typename Fn>
auto QueueDb::Read(Fn&& fn) -> decltype(fn(std::declval<Conn&>())) {
  ReaderLease reader(this);
  Conn& c = *reader.conn;
  sqlite3* h = c.db.handle();
  for (int attempt = 0;; ++attempt) {
    try {
      // One read transaction: every statement of fn sees the same committed snapshot.
      c.db.Exec("BEGIN");
      auto result = fn(c);
      c.db.Exec("COMMIT");
      return result;
    } catch (const SqliteError& e) {
      RollbackIfOpen(h);
      if (!IsBusy(e.code()) || attempt >= kBusyRetries) throw;
    } catch (...) {
      RollbackIfOpen(h);
      throw;
    }
    BackOff(attempt);
  }
}

void QueueDb::NotifyChange() {
  {
    std::lock_guard<std::mutex> lock(change_mu_);
    ++change_seq_;
  }
  change_cv_.notify_all();
}

std::uint64_t QueueDb::ChangeSeq() {
  std::lock_guard<std::mutex> lock(change_mu_);
  return change_seq_;
}

std::uint64_t QueueDb::WaitForChange(std::uint64_t seen,
                                     std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(change_mu_);
  change_cv_.wait_until(lock, deadline, [&] { return change_seq_ != seen; });
  return change_seq_;
}

void QueueDb::WakeAll() {
  std::lock_guard<std::mutex> lock(change_mu_);
  change_cv_.notify_all();
}

// ---------------------------------------------------------------- reading records

namespace {

// runs.seed is the seed's decimal text (schema version 3).
std::string SeedText(std::uint64_t seed) { return std::to_string(seed); }

std::uint64_t SeedOfColumn(Stmt& q, int column) {
  const std::string text = q.Text(column);
  std::uint64_t seed = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), seed);
  if (ec != std::errc() || end != text.data() + text.size() || text.empty()) {
    throw SqliteError(
        "runs.seed = '" + text + "': not the decimal digits of a 64-bit unsigned seed",
        SQLITE_MISMATCH);
  }
  return seed;
}

constexpr const char* kRunColumns =
    "r.id, r.ensemble_id, r.idx, r.sweep_point, r.seed_index, r.seed, r.state, "
    "r.attempts_used, r.max_attempts, r.worker_id, r.lease_expires_ms, r.p_sim_time_s, "
    "r.p_end_time_s, r.p_step, r.p_steps_per_s, r.p_eta_s, r.p_updated_ms, r.created_ms, "
    "r.finished_ms, r.error, r.case_sha256, r.result_path, r.result_bytes, r.result_sha256, "
    "r.cancel_requested, EXISTS (SELECT 1 FROM checkpoints k WHERE k.run_id = r.id)";

// The columns of kRunColumns; the sweep values come from LoadSweepValues.
RunRecord RunFromRow(Stmt& q) {
  RunRecord r;
  r.id = q.Int(0);
  r.ensemble_id = q.Int(1);
  r.index = static_cast<std::uint32_t>(q.Int(2));
  r.sweep_point = static_cast<std::uint32_t>(q.Int(3));
  r.seed_index = static_cast<std::uint32_t>(q.Int(4));
  r.seed = SeedOfColumn(q, 5);
  r.state = static_cast<RunState>(q.Int(6));
  r.attempts_used = static_cast<std::uint32_t>(q.Int(7));
  r.max_attempts = static_cast<std::uint32_t>(q.Int(8));
  r.worker_id = q.Text(9);
  r.lease_expires_ms = q.Int(10);
  r.progress.sim_time_s = q.Dbl(11);
  r.progress.end_time_s = q.Dbl(12);
  r.progress.step = static_cast<std::uint64_t>(q.Int(13));
  r.progress.steps_per_s = q.Dbl(14);
  r.progress.eta_s = q.Dbl(15);
  r.progress.updated_ms = q.Int(16);
  r.created_ms = q.Int(17);
  r.finished_ms = q.Int(18);
  r.error = q.Text(19);
  r.case_sha256 = q.Text(20);
  r.result_path = q.Text(21);
  r.result_bytes = static_cast<std::uint64_t>(q.Int(22));
  r.result_sha256 = q.Text(23);
  r.cancel_requested = q.Int(24) != 0;
  r.has_checkpoint = q.Int(25) != 0;
  return r;
}

}  // namespace

namespace detail {

// Helpers that run inside a transaction on any connection.
struct Ops {
  using Conn = QueueDb::Conn;

  static void LoadAttempts(Conn& c, RunRecord& r) {
    auto q = c.Prepare(
        "SELECT number, worker_id, started_ms, ended_ms, outcome FROM attempts WHERE run_id = ? "
        "ORDER BY number");
    q.BindAll(r.id);
    while (q.Step()) {
      r.attempts.push_back(
          {static_cast<std::uint32_t>(q.Int(0)), q.Text(1), q.Int(2), q.Int(3), q.Text(4)});
    }
  }

  static void LoadSweepValues(Conn& c, RunRecord& r) {
    auto q = c.Prepare("SELECT path, value FROM run_sweep_values WHERE run_id = ? ORDER BY ord");
    q.BindAll(r.id);
    while (q.Step()) r.sweep.push_back({q.Text(0), q.Text(1)});
  }

  static RunRecord LoadRun(Conn& c, std::int64_t id) {
    auto q = c.Prepare(std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id = ?");
    q.BindAll(id);
    if (!q.Step()) {
      throw QueueError(QueueError::Kind::kNotFound, RunName(id) + ": no such run");
    }
    RunRecord r = RunFromRow(q);
    LoadSweepValues(c, r);
    LoadAttempts(c, r);
    return r;
  }

  static EnsembleRecord LoadEnsemble(Conn& c, std::int64_t id) {
    EnsembleRecord e;
    {
      auto q = c.Prepare(
          "SELECT e.id, e.label, c.name, c.sha256, c.text, e.sweep_axes, e.seed_count, "
          "e.sweep_points, e.max_attempts, e.created_ms FROM ensembles e JOIN cases c ON c.id = "
          "e.case_id WHERE e.id = ?");
      q.BindAll(id);
      if (!q.Step()) {
        throw QueueError(QueueError::Kind::kNotFound, EnsembleName(id) + ": no such ensemble");
      }
      e.id = q.Int(0);
      e.label = q.Text(1);
      e.case_name = q.Text(2);
      e.case_sha256 = q.Text(3);
      e.case_text = q.Text(4);
      e.sweep = DecodeAxes(q.Text(5));
      e.seed_count = static_cast<std::uint32_t>(q.Int(6));
      e.sweep_points = static_cast<std::uint32_t>(q.Int(7));
      e.max_attempts = static_cast<std::uint32_t>(q.Int(8));
      e.created_ms = q.Int(9);
    }
    auto q = c.Prepare("SELECT state, COUNT(*) FROM runs WHERE ensemble_id = ? GROUP BY state");
    q.BindAll(id);
    while (q.Step()) {
      const auto n = static_cast<std::uint32_t>(q.Int(1));
      switch (static_cast<RunState>(q.Int(0))) {
        case RunState::kQueued:
          e.queued += n;
          break;
        case RunState::kLeased:
        case RunState::kRunning:
          e.running += n;
          break;
        case RunState::kSucceeded:
          e.succeeded += n;
          break;
        case RunState::kFailed:
          e.failed += n;
          break;
        case RunState::kCancelled:
          e.cancelled += n;
          break;
      }
      e.total += n;
    }
    return e;
  }

  // The lease row of a run, for the checks of the worker calls.
  struct LeaseRow {
    RunState state;
    std::string token;
    std::int64_t expires_ms;
    std::string result_sha256;
  };

  static LeaseRow LoadLease(Conn& c, std::int64_t id) {
    auto q = c.Prepare(
        "SELECT state, COALESCE(lease_token, ''), lease_expires_ms, result_sha256 FROM runs "
        "WHERE id = ?");
    q.BindAll(id);
    if (!q.Step()) throw QueueError(QueueError::Kind::kNotFound, RunName(id) + ": no such run");
    return {static_cast<RunState>(q.Int(0)), q.Text(1), q.Int(2), q.Text(3)};
  }

  // Why a lease is no longer valid; empty when it is (state LEASED/RUNNING, token, not expired).
  static std::string LeaseProblem(std::int64_t id, const LeaseRow& l, const std::string& token,
                                  std::int64_t now) {
    const std::string run = RunName(id);
    if (!SameToken(l.token, token)) {
      if (l.state == RunState::kLeased || l.state == RunState::kRunning) {
        return "lease lost: " + run +
               " is leased under another token (the lease expired and the "
               "run went to another worker, or the token is wrong)";
      }
      return std::string("lease lost: ") + run + " is " + RunStateName(l.state) +
             " and this token does not hold it";
    }
    if (l.state == RunState::kCancelled) return "lease lost: " + run + " was cancelled";
    if (l.state != RunState::kLeased && l.state != RunState::kRunning) {
      return std::string("lease lost: ") + run + " is " + RunStateName(l.state);
    }
    if (l.expires_ms <= now) {
      return "lease lost: the lease of " + run + " expired " + std::to_string(now - l.expires_ms) +
             " ms ago";
    }
    return "";
  }

  // LeaseProblem, and when the problem is the caller's own lease having expired, that lease is
  // reaped in the caller's transaction (requeued or failed, attempt spent) before it is reported.
  static std::string CheckLeaseOrReap(Conn& c, std::int64_t id, const LeaseRow& l,
                                      const std::string& token, std::int64_t now) {
    std::string lost = LeaseProblem(id, l, token, now);
    if (!lost.empty() && SameToken(l.token, token) && l.expires_ms <= now &&
        (l.state == RunState::kLeased || l.state == RunState::kRunning)) {
      ExpireLease(c, id, now);
    }
    return lost;
  }

  // The reason of every attempt, for a FAILED run's error.
  static std::string AttemptReasons(Conn& c, std::int64_t id) {
    auto q = c.Prepare(
        "SELECT number, worker_id, outcome FROM attempts WHERE run_id = ? ORDER BY number");
    q.BindAll(id);
    std::string out;
    while (q.Step()) {
      if (!out.empty()) out += "; ";
      out += "attempt " + std::to_string(q.Int(0)) + " (" + q.Text(1) + "): " + q.Text(2);
    }
    return out;
  }

  static void EndAttempt(Conn& c, std::int64_t id, std::int64_t now, const std::string& outcome) {
    c.Prepare("UPDATE attempts SET ended_ms = ?, outcome = ? WHERE run_id = ? AND ended_ms = 0")
        .BindAll(now, outcome, id)
        .Run();
  }

  // Ends the current attempt with `outcome` (it spent an attempt); requeues the run while attempts
  // remain and `retry`, else fails it with every attempt's reason.
  static void EndSpentAttempt(Conn& c, std::int64_t id, std::int64_t now,
                              const std::string& outcome, bool retry) {
    EndAttempt(c, id, now, outcome);
    auto q = c.Prepare("SELECT attempts_used, max_attempts FROM runs WHERE id = ?");
    q.BindAll(id);
    q.Step();
    const bool spent = q.Int(0) >= q.Int(1);
    if (retry && !spent) {
      c.Prepare(
           "UPDATE runs SET state = ?, worker_id = '', lease_token = NULL, lease_expires_ms = 0 "
           "WHERE id = ?")
          .BindAll(RunState::kQueued, id)
          .Run();
      return;
    }
    std::string error = AttemptReasons(c, id);
    if (retry && spent) error += "; no attempts left";
    c.Prepare(
         "UPDATE runs SET state = ?, worker_id = '', lease_token = NULL, lease_expires_ms = 0, "
         "error = ?, finished_ms = ? WHERE id = ?")
        .BindAll(RunState::kFailed, error, now, id)
        .Run();
  }

  static void ExpireLease(Conn& c, std::int64_t id, std::int64_t now) {
    EndSpentAttempt(c, id, now, "lease expired", true);
  }

  static void StoreProgress(Conn& c, std::int64_t id, const Progress& p, std::int64_t now) {
    c.Prepare(
         "UPDATE runs SET p_sim_time_s = ?, p_end_time_s = ?, p_step = ?, p_steps_per_s = ?, "
         "p_eta_s = ?, p_updated_ms = ? WHERE id = ?")
        .BindAll(p.sim_time_s, p.end_time_s, p.step, p.steps_per_s, p.eta_s,
                 p.updated_ms ? p.updated_ms : now, id)
        .Run();
  }

  // Recomputes n, mean, sample standard deviation and the Student-t 95% CI of every (probe,
  // metric) over the succeeded runs of one sweep point (analysis::Summarize).
  static void RecomputeStats(Conn& c, std::int64_t ensemble, std::int64_t sweep_point) {
    auto q = c.Prepare(
        "SELECT m.probe, m.metric, m.value FROM metrics m JOIN runs r ON r.id = m.run_id "
        "WHERE r.ensemble_id = ? AND r.sweep_point = ? AND r.state = ? "
        "ORDER BY m.probe, m.metric, m.run_id");
    q.BindAll(ensemble, sweep_point, RunState::kSucceeded);
    std::map<std::pair<std::string, std::string>, std::vector<double>> groups;
    while (q.Step()) groups[{q.Text(0), q.Text(1)}].push_back(q.Dbl(2));
    for (const auto& [key, values] : groups) {
      const auto s = analysis::Summarize(values);
      c.Prepare(
           "INSERT INTO ensemble_stats (ensemble_id, sweep_point, probe, metric, n, mean, stddev, "
           "ci95_low, ci95_high) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) "
           "ON CONFLICT (ensemble_id, sweep_point, probe, metric) DO UPDATE SET n = excluded.n, "
           "mean = excluded.mean, stddev = excluded.stddev, ci95_low = excluded.ci95_low, "
           "ci95_high = excluded.ci95_high")
          .BindAll(ensemble, sweep_point, key.first, key.second, s.n, s.mean, s.stddev,
                   s.ci95_low(), s.ci95_high())
          .Run();
    }
  }

  static void CancelOne(Conn& c, std::int64_t id, RunState state, std::int64_t now) {
    if (state == RunState::kLeased || state == RunState::kRunning) {
      EndAttempt(c, id, now, "cancelled");
    }
    // The lease token stays, so the worker's next heartbeat is answered with cancel = true.
    c.Prepare(
         "UPDATE runs SET state = ?, cancel_requested = 1, finished_ms = ?, error = "
         "'cancelled by a client' WHERE id = ?")
        .BindAll(RunState::kCancelled, now, id)
        .Run();
  }
};

}  // namespace detail

using detail::Ops;

// ---------------------------------------------------------------- clients

SubmitOutcome QueueDb::Submit(const NewEnsemble& e) {
  return Write([&](Conn& c) {
    SubmitOutcome out;
    out.case_sha256 = e.case_sha256;
    if (!e.idempotency_key.empty()) {
      auto q = c.Prepare(
          "SELECT e.id, c.sha256 FROM ensembles e JOIN cases c ON c.id = e.case_id "
          "WHERE e.idempotency_key = ?");
      q.BindAll(e.idempotency_key);
      if (q.Step()) {
        out.ensemble_id = q.Int(0);
        out.case_sha256 = q.Text(1);
        out.existing = true;
        auto r = c.Prepare("SELECT id FROM runs WHERE ensemble_id = ? ORDER BY idx");
        r.BindAll(out.ensemble_id);
        while (r.Step()) out.run_ids.push_back(r.Int(0));
        return out;
      }
    }
    const std::int64_t now = NowMs();
    c.Prepare(
         "INSERT INTO cases (sha256, name, text, created_ms) VALUES (?, ?, ?, ?) "
         "ON CONFLICT (sha256) DO NOTHING")
        .BindAll(e.case_sha256, e.case_name, e.case_text, now)
        .Run();
    std::int64_t case_id = 0;
    {
      auto q = c.Prepare("SELECT id FROM cases WHERE sha256 = ?");
      q.BindAll(e.case_sha256);
      q.Step();
      case_id = q.Int(0);
    }
    {
      auto q = c.Prepare(
          "INSERT INTO ensembles (label, case_id, sweep_axes, seed_count, sweep_points, "
          "max_attempts, idempotency_key, created_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
      q.BindAll(e.label, case_id, EncodeAxes(e.sweep), e.seed_count, e.sweep_points, e.max_attempts,
                "", now);
      if (e.idempotency_key.empty()) {
        q.Bind(7, nullptr);
      } else {
        q.Bind(7, e.idempotency_key);
      }
      q.Run();
    }
    out.ensemble_id = c.LastId();
    std::uint32_t index = 0;
    for (const auto& r : e.runs) {
      c.Prepare(
           "INSERT INTO runs (ensemble_id, idx, sweep_point, seed_index, seed, case_sha256, "
           "state, max_attempts, created_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
          .BindAll(out.ensemble_id, index++, r.sweep_point, r.seed_index, SeedText(r.seed),
                   r.case_sha256, RunState::kQueued, e.max_attempts, now)
          .Run();
      const std::int64_t run_id = c.LastId();
      InsertSweepValues(c, run_id, r.sweep);
      out.run_ids.push_back(run_id);
    }
    return out;
  });
}

RunRecord QueueDb::GetRun(std::int64_t run_id) {
  return Read([&](Conn& c) { return Ops::LoadRun(c, run_id); });
}

EnsembleRecord QueueDb::GetEnsemble(std::int64_t ensemble_id) {
  return Read([&](Conn& c) { return Ops::LoadEnsemble(c, ensemble_id); });
}

RunPage QueueDb::ListRuns(const RunFilter& f) {
  return Read([&](Conn& c) {
    if (f.ensemble_id) Ops::LoadEnsemble(c, f.ensemble_id);  // NOT_FOUND for an unknown ensemble
    std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.id > ?1";
    if (f.ensemble_id) sql += " AND r.ensemble_id = ?2";
    if (f.state_mask) sql += " AND ((?3 >> r.state) & 1) = 1";
    sql += " ORDER BY r.id LIMIT ?4";
    auto q = c.Prepare(sql);
    q.Bind(1, f.after_id);
    if (f.ensemble_id) q.Bind(2, f.ensemble_id);
    if (f.state_mask) q.Bind(3, f.state_mask);
    q.Bind(4, static_cast<std::int64_t>(f.limit) + 1);
    RunPage page;
    while (q.Step()) page.runs.push_back(RunFromRow(q));
    if (page.runs.size() > f.limit) {
      page.runs.pop_back();
      page.next = page.runs.back().id;
    }
    for (auto& r : page.runs) {
      Ops::LoadSweepValues(c, r);
      Ops::LoadAttempts(c, r);
    }
    return page;
  });
}

RunRecord QueueDb::CancelRun(std::int64_t run_id) {
  return Write([&](Conn& c) {
    const auto l = Ops::LoadLease(c, run_id);
    if (IsTerminal(l.state)) {
      throw QueueError(QueueError::Kind::kFailedPrecondition,
                       RunName(run_id) + " is " + RunStateName(l.state) +
                           ": a finished run cannot be cancelled");
    }
    Ops::CancelOne(c, run_id, l.state, NowMs());
    return Ops::LoadRun(c, run_id);
  });
}

EnsembleRecord QueueDb::CancelEnsemble(std::int64_t ensemble_id) {
  return Write([&](Conn& c) {
    Ops::LoadEnsemble(c, ensemble_id);
    std::vector<std::pair<std::int64_t, RunState>> open;
    {
      auto q = c.Prepare("SELECT id, state FROM runs WHERE ensemble_id = ? AND state < ?");
      q.BindAll(ensemble_id, RunState::kSucceeded);
      while (q.Step()) open.emplace_back(q.Int(0), static_cast<RunState>(q.Int(1)));
    }
    const std::int64_t now = NowMs();
    for (const auto& [id, state] : open) Ops::CancelOne(c, id, state, now);
    return Ops::LoadEnsemble(c, ensemble_id);
  });
}

MetricPage QueueDb::QueryMetrics(const MetricFilter& f) {
  return Read([&](Conn& c) {
    if (f.ensemble_id) Ops::LoadEnsemble(c, f.ensemble_id);
    if (f.run_id) Ops::LoadLease(c, f.run_id);
    // The SQL is assembled from fixed fragments only; every value is bound.
    std::string sql =
        "SELECT m.rowid, m.run_id, r.ensemble_id, r.sweep_point, r.seed, m.probe, m.metric, "
        "m.value FROM metrics m JOIN runs r ON r.id = m.run_id WHERE m.rowid > ?1";
    if (f.ensemble_id) sql += " AND r.ensemble_id = ?2";
    if (f.run_id) sql += " AND m.run_id = ?3";
    if (f.has_probe || !f.probe.empty()) sql += " AND m.probe = ?4";
    if (!f.metric.empty()) sql += " AND m.metric = ?5";
    if (f.sweep_point) sql += " AND r.sweep_point = ?6";
    sql += " ORDER BY m.rowid LIMIT ?7";
    auto q = c.Prepare(sql);
    q.Bind(1, f.after);
    if (f.ensemble_id) q.Bind(2, f.ensemble_id);
    if (f.run_id) q.Bind(3, f.run_id);
    if (f.has_probe || !f.probe.empty()) q.Bind(4, f.probe);
    if (!f.metric.empty()) q.Bind(5, f.metric);
    if (f.sweep_point) q.Bind(6, *f.sweep_point);
    q.Bind(7, static_cast<std::int64_t>(f.limit) + 1);
    MetricPage page;
    std::vector<std::int64_t> cursors;
    while (q.Step()) {
      cursors.push_back(q.Int(0));
      page.rows.push_back({q.Int(1), q.Int(2), static_cast<std::uint32_t>(q.Int(3)),
                           SeedOfColumn(q, 4), q.Text(5), q.Text(6), q.Dbl(7)});
    }
    if (page.rows.size() > f.limit) {
      page.rows.pop_back();
      page.next = cursors[page.rows.size() - 1];
    }
    return page;
  });
}

std::vector<StatRecord> QueueDb::GetStats(std::int64_t ensemble_id, const std::string& probe,
                                          const std::string& metric) {
  return Read([&](Conn& c) {
    Ops::LoadEnsemble(c, ensemble_id);
    std::string sql =
        "SELECT sweep_point, probe, metric, n, mean, stddev, ci95_low, ci95_high FROM "
        "ensemble_stats WHERE ensemble_id = ?1";
    if (!probe.empty()) sql += " AND probe = ?2";
    if (!metric.empty()) sql += " AND metric = ?3";
    sql += " ORDER BY sweep_point, probe, metric";
    auto q = c.Prepare(sql);
    q.Bind(1, ensemble_id);
    if (!probe.empty()) q.Bind(2, probe);
    if (!metric.empty()) q.Bind(3, metric);
    std::vector<StatRecord> out;
    while (q.Step()) {
      out.push_back({static_cast<std::uint32_t>(q.Int(0)), q.Text(1), q.Text(2),
                     static_cast<std::uint32_t>(q.Int(3)), q.Dbl(4), q.Dbl(5), q.Dbl(6), q.Dbl(7)});
    }
    return out;
  });
}

SweepPointResults QueueDb::SweepPointRuns(std::int64_t ensemble_id, std::uint32_t sweep_point) {
  return Read([&](Conn& c) {
    SweepPointResults out;
    {
      auto q = c.Prepare(
          "SELECT id, result_path FROM runs WHERE ensemble_id = ? AND sweep_point = ? AND "
          "state = ? ORDER BY id");
      q.BindAll(ensemble_id, sweep_point, RunState::kSucceeded);
      while (q.Step()) out.succeeded.push_back({q.Int(0), q.Text(1)});
    }
    auto q = c.Prepare(
        "SELECT COALESCE(MIN(id), 0) FROM runs WHERE ensemble_id = ? AND sweep_point = ? AND "
        "state IN (?, ?, ?)");
    q.BindAll(ensemble_id, sweep_point, RunState::kQueued, RunState::kLeased, RunState::kRunning);
    if (q.Step()) out.first_unfinished = q.Int(0);
    return out;
  });
}

std::vector<std::pair<std::int64_t, std::uint32_t>> QueueDb::SweepPointsWithResults() {
  return Read([&](Conn& c) {
    auto q = c.Prepare(
        "SELECT DISTINCT ensemble_id, sweep_point FROM runs WHERE state = ? "
        "ORDER BY ensemble_id, sweep_point");
    q.BindAll(RunState::kSucceeded);
    std::vector<std::pair<std::int64_t, std::uint32_t>> out;
    while (q.Step()) out.emplace_back(q.Int(0), static_cast<std::uint32_t>(q.Int(1)));
    return out;
  });
}

// ---------------------------------------------------------------- workers

std::optional<LeaseGrant> QueueDb::Lease(const std::string& worker_id, std::uint32_t threads,
                                         std::int64_t lease_ms) {
  return Write([&](Conn& c) -> std::optional<LeaseGrant> {
    LeaseGrant g;
    {
      auto q = c.Prepare(
          "SELECT r.id, r.seed, EXISTS (SELECT 1 FROM checkpoints k WHERE k.run_id = r.id), "
          "r.case_sha256, t.text, c.text FROM runs r JOIN ensembles e ON e.id = r.ensemble_id "
          "JOIN cases c ON c.id = e.case_id LEFT JOIN run_case_texts t ON t.run_id = r.id "
          "WHERE r.state = ? ORDER BY r.id LIMIT 1");
      q.BindAll(RunState::kQueued);
      if (!q.Step()) return std::nullopt;
      g.run_id = q.Int(0);
      g.seed = SeedOfColumn(q, 1);
      g.has_checkpoint = q.Int(2) != 0;
      g.case_sha256 = q.Text(3);
      g.case_text = q.Text(4);
      g.ensemble_case_text = q.Text(5);
    }
    {
      RunRecord r;
      r.id = g.run_id;
      Ops::LoadSweepValues(c, r);
      g.sweep = std::move(r.sweep);
    }
    {
      auto q = c.Prepare("SELECT COALESCE(MAX(number), 0) + 1 FROM attempts WHERE run_id = ?");
      q.BindAll(g.run_id);
      q.Step();
      g.attempt = static_cast<std::uint32_t>(q.Int(0));
    }
    const std::int64_t now = NowMs();
    g.lease_token = RandomToken();
    g.expires_ms = now + lease_ms;
    c.Prepare(
         "UPDATE runs SET state = ?, worker_id = ?, threads = ?, lease_token = ?, "
         "lease_expires_ms = ?, attempts_used = attempts_used + 1 WHERE id = ?")
        .BindAll(RunState::kLeased, worker_id, threads, g.lease_token, g.expires_ms, g.run_id)
        .Run();
    c.Prepare("INSERT INTO attempts (run_id, number, worker_id, started_ms) VALUES (?, ?, ?, ?)")
        .BindAll(g.run_id, g.attempt, worker_id, now)
        .Run();
    return g;
  });
}

HeartbeatOutcome QueueDb::Heartbeat(std::int64_t run_id, const std::string& token,
                                    const Progress& p, std::int64_t lease_ms) {
  std::string lost;
  auto out = Write([&](Conn& c) {
    HeartbeatOutcome o;
    const auto l = Ops::LoadLease(c, run_id);
    const std::int64_t now = NowMs();
    if (l.state == RunState::kCancelled && SameToken(l.token, token)) {
      o.cancel = true;
      o.expires_ms = l.expires_ms;
      return o;
    }
    // An expired lease is reaped here, committed with this transaction, and reported lost.
    lost = Ops::CheckLeaseOrReap(c, run_id, l, token, now);
    if (!lost.empty()) return o;
    o.expires_ms = now + lease_ms;
    c.Prepare("UPDATE runs SET state = ?, lease_expires_ms = ? WHERE id = ?")
        .BindAll(RunState::kRunning, o.expires_ms, run_id)
        .Run();
    Ops::StoreProgress(c, run_id, p, now);
    return o;
  });
  if (!lost.empty()) throw QueueError(QueueError::Kind::kLeaseLost, lost);
  return out;
}

void QueueDb::CheckLease(std::int64_t run_id, const std::string& token) {
  Read([&](Conn& c) {
    const std::string problem =
        Ops::LeaseProblem(run_id, Ops::LoadLease(c, run_id), token, NowMs());
    if (!problem.empty()) throw QueueError(QueueError::Kind::kLeaseLost, problem);
    return true;
  });
}

bool QueueDb::CheckUpload(std::int64_t run_id, const std::string& token,
                          const std::string& sha256) {
  return Read([&](Conn& c) {
    const auto l = Ops::LoadLease(c, run_id);
    if (l.state == RunState::kSucceeded && SameToken(l.token, token)) {
      if (l.result_sha256 == sha256) return true;
      throw QueueError(QueueError::Kind::kFailedPrecondition,
                       RunName(run_id) + " already SUCCEEDED with result sha256 " +
                           l.result_sha256 + ", not " + sha256);
    }
    const std::string problem = Ops::LeaseProblem(run_id, l, token, NowMs());
    if (!problem.empty()) throw QueueError(QueueError::Kind::kLeaseLost, problem);
    return false;
  });
}

UploadOutcome QueueDb::CompleteUpload(std::int64_t run_id, const std::string& token,
                                      const StagedFile& file,
                                      const std::vector<MetricValue>& metrics) {
  {
    std::set<std::pair<std::string, std::string>> seen;
    for (const auto& m : metrics) {
      if (!seen.insert({m.probe, m.metric}).second) {
        throw QueueError(QueueError::Kind::kInvalidArgument,
                         "metrics: probe '" + m.probe + "' metric '" + m.metric +
                             "' appears twice: each (probe, metric) once per run");
      }
    }
  }
  std::string lost;
  auto out = Write([&](Conn& c) {
    UploadOutcome o;
    const auto l = Ops::LoadLease(c, run_id);
    const std::int64_t now = NowMs();
    if (l.state == RunState::kSucceeded && SameToken(l.token, token)) {
      if (l.result_sha256 != file.sha256) {
        throw QueueError(QueueError::Kind::kFailedPrecondition,
                         RunName(run_id) + " already SUCCEEDED with result sha256 " +
                             l.result_sha256 + ", not " + file.sha256);
      }
      o.duplicate = true;
      o.run = Ops::LoadRun(c, run_id);
      return o;
    }
    lost = Ops::CheckLeaseOrReap(c, run_id, l, token, now);
    if (!lost.empty()) return o;
    // The file goes into place under the write lock after the lease check, so an upload whose
    // lease was lost never replaces a stored result. A crash before COMMIT leaves a file that no
    // SUCCEEDED row points to; the run is rerun after its lease expires and overwrites it.
    MoveIntoPlace(file);
    std::int64_t ensemble = 0, sweep_point = 0;
    {
      auto q = c.Prepare("SELECT ensemble_id, sweep_point FROM runs WHERE id = ?");
      q.BindAll(run_id);
      q.Step();
      ensemble = q.Int(0);
      sweep_point = q.Int(1);
    }
    c.Prepare(
         "UPDATE runs SET state = ?, finished_ms = ?, result_path = ?, result_bytes = ?, "
         "result_sha256 = ?, lease_expires_ms = 0 WHERE id = ?")
        .BindAll(RunState::kSucceeded, now, file.final_path, file.bytes, file.sha256, run_id)
        .Run();
    Ops::EndAttempt(c, run_id, now, "succeeded");
    for (const auto& m : metrics) {
      c.Prepare("INSERT INTO metrics (run_id, probe, metric, value) VALUES (?, ?, ?, ?)")
          .BindAll(run_id, m.probe, m.metric, m.value)
          .Run();
    }
    Ops::RecomputeStats(c, ensemble, sweep_point);
    o.run = Ops::LoadRun(c, run_id);
    return o;
  });
  if (!lost.empty()) throw QueueError(QueueError::Kind::kLeaseLost, lost);
  return out;
}

RunRecord QueueDb::FailRun(std::int64_t run_id, const std::string& token, const std::string& reason,
                           bool retryable) {
  std::string lost;
  auto out = Write([&](Conn& c) {
    const auto l = Ops::LoadLease(c, run_id);
    const std::int64_t now = NowMs();
    lost = Ops::CheckLeaseOrReap(c, run_id, l, token, now);
    if (!lost.empty()) return RunRecord{};
    Ops::EndSpentAttempt(c, run_id, now, reason.empty() ? "failed (no reason given)" : reason,
                         retryable);
    return Ops::LoadRun(c, run_id);
  });
  if (!lost.empty()) throw QueueError(QueueError::Kind::kLeaseLost, lost);
  return out;
}

RunRecord QueueDb::ReleaseRun(std::int64_t run_id, const std::string& token,
                              const std::optional<StagedFile>& checkpoint, const Progress& p) {
  std::string lost;
  auto out = Write([&](Conn& c) {
    const auto l = Ops::LoadLease(c, run_id);
    const std::int64_t now = NowMs();
    lost = Ops::CheckLeaseOrReap(c, run_id, l, token, now);
    if (!lost.empty()) return RunRecord{};
    if (checkpoint) {
      MoveIntoPlace(*checkpoint);
      c.Prepare(
           "INSERT INTO checkpoints (run_id, path, bytes, sha256, created_ms) VALUES (?, ?, ?, ?, "
           "?) ON CONFLICT (run_id) DO UPDATE SET path = excluded.path, bytes = excluded.bytes, "
           "sha256 = excluded.sha256, created_ms = excluded.created_ms")
          .BindAll(run_id, checkpoint->final_path, checkpoint->bytes, checkpoint->sha256, now)
          .Run();
    }
    Ops::EndAttempt(c, run_id, now, "released");
    c.Prepare(
         "UPDATE runs SET state = ?, worker_id = '', lease_token = NULL, lease_expires_ms = 0, "
         "attempts_used = MAX(attempts_used - 1, 0) WHERE id = ?")
        .BindAll(RunState::kQueued, run_id)
        .Run();
    Ops::StoreProgress(c, run_id, p, now);
    return Ops::LoadRun(c, run_id);
  });
  if (!lost.empty()) throw QueueError(QueueError::Kind::kLeaseLost, lost);
  return out;
}

StagedFile QueueDb::Checkpoint(std::int64_t run_id, const std::string& token) {
  return Read([&](Conn& c) {
    const auto l = Ops::LoadLease(c, run_id);
    const std::string problem = Ops::LeaseProblem(run_id, l, token, NowMs());
    if (!problem.empty()) throw QueueError(QueueError::Kind::kLeaseLost, problem);
    auto q = c.Prepare("SELECT path, bytes, sha256 FROM checkpoints WHERE run_id = ?");
    q.BindAll(run_id);
    if (!q.Step()) {
      throw QueueError(QueueError::Kind::kFailedPrecondition,
                       RunName(run_id) + " has no checkpoint (it was never released with one)");
    }
    StagedFile f;
    f.final_path = q.Text(0);
    f.bytes = static_cast<std::uint64_t>(q.Int(1));
    f.sha256 = q.Text(2);
    return f;
  });
}

int QueueDb::ReapExpired() {
  return Write([&](Conn& c) {
    const std::int64_t now = NowMs();
    std::vector<std::int64_t> expired;
    {
      auto q = c.Prepare(
          "SELECT id FROM runs WHERE state IN (?, ?) AND lease_expires_ms <= ? ORDER BY id");
      q.BindAll(RunState::kLeased, RunState::kRunning, now);
      while (q.Step()) expired.push_back(q.Int(0));
    }
    for (const auto id : expired) Ops::ExpireLease(c, id, now);
    return static_cast<int>(expired.size());
  });
}

}  // namespace riser::store
