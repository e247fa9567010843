#include "store/sqlite_db.h"

namespace riser::store {

SqliteDb::SqliteDb(const std::string& path, int busy_timeout_ms) : path_(path) {
  const int rc =
      sqlite3_open_v2(path.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqliteError("cannot open database '" + path + "': " + msg, rc);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, busy_timeout_ms);
  Exec("PRAGMA foreign_keys = ON");
  if (path != ":memory:") {
    Exec("PRAGMA journal_mode = WAL");
    // In WAL mode NORMAL is durable against application crashes (kill -9); only a power loss can
    // roll back the last transactions.
    Exec("PRAGMA synchronous = NORMAL");
  }
}

SqliteDb::~SqliteDb() { sqlite3_close_v2(db_); }

void SqliteDb::Fail(const std::string& context, int rc) {
  throw SqliteError(context + ": " + sqlite3_errmsg(db_) + " (" + path_ + ")", rc);
}

void SqliteDb::Exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw SqliteError("SQL failed: " + msg + " in: " + sql.substr(0, 200), rc);
  }
}

void SqliteDb::Transaction(const std::function<void()>& fn) {
  Exec("BEGIN IMMEDIATE");
  try {
    fn();
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  Exec("COMMIT");
}

int SqliteDb::SchemaVersion() {
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db_, "PRAGMA user_version", -1, &st, nullptr);
  if (rc != SQLITE_OK) Fail("PRAGMA user_version", rc);
  rc = sqlite3_step(st);
  const int version = rc == SQLITE_ROW ? sqlite3_column_int(st, 0) : 0;
  sqlite3_finalize(st);
  if (rc != SQLITE_ROW) Fail("PRAGMA user_version", rc);
  return version;
}

void SqliteDb::Migrate(const std::vector<Migration>& migrations) {
  for (std::size_t k = 0; k < migrations.size(); ++k) {
    if (migrations[k].version != static_cast<int>(k) + 1) {
      throw std::invalid_argument("migrations must be numbered 1, 2, 3, ...; entry " +
                                  std::to_string(k) + " has version " +
                                  std::to_string(migrations[k].version));
    }
  }
  const int stored = SchemaVersion();
  const int latest = static_cast<int>(migrations.size());
  if (stored > latest) {
    throw SqliteError("database '" + path_ + "' has schema version " + std::to_string(stored) +
                          ", newer than this program's " + std::to_string(latest) +
                          "; refusing to touch it",
                      SQLITE_MISMATCH);
  }
  for (int v = stored + 1; v <= latest; ++v) {
    Transaction([&] {
      Exec(migrations[v - 1].sql);
      if (migrations[v - 1].convert) migrations[v - 1].convert(*this);
      Exec("PRAGMA user_version = " + std::to_string(v));
    });
  }
}

std::string SqliteDb::JournalMode() {
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db_, "PRAGMA journal_mode", -1, &st, nullptr);
  if (rc != SQLITE_OK) Fail("PRAGMA journal_mode", rc);
  std::string mode;
  if (sqlite3_step(st) == SQLITE_ROW) {
    mode = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  }
  sqlite3_finalize(st);
  return mode;
}

Stmt::~Stmt() {
  sqlite3_reset(st_);
  sqlite3_clear_bindings(st_);
}

bool Stmt::Step() {
  const int rc = sqlite3_step(st_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  Throw("step", rc);
}

void Stmt::Run() {
  while (Step()) {
  }
}

std::string Stmt::Text(int col) {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(st_, col));
  return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(st_, col))) : "";
}

void Stmt::Throw(const char* what, int rc) {
  throw SqliteError(std::string("SQL ") + what + " failed: " + sqlite3_errmsg(db_) +
                        " in: " + std::string(sqlite3_sql(st_)).substr(0, 160),
                    rc);
}

StatementCache::~StatementCache() {
  for (auto& [sql, st] : cache_) sqlite3_finalize(st);
}

Stmt StatementCache::Prepare(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* st = nullptr;
    const int rc =
        sqlite3_prepare_v3(db_.handle(), sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, &st, nullptr);
    if (rc != SQLITE_OK) {
      throw SqliteError(std::string("SQL prepare failed: ") + sqlite3_errmsg(db_.handle()) +
                            " in: " + sql.substr(0, 160),
                        rc);
    }
    it = cache_.emplace(sql, st).first;
  }
  return Stmt(db_.handle(), it->second);
}

}  // namespace riser::store
