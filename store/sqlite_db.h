// A SQLite connection for riser's durable state: WAL journal (readers never block the writer),
// a busy timeout (so SQLITE_BUSY is retried inside SQLite, not returned to callers), foreign keys
// on, and versioned schema migrations applied each in one transaction.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace riser::store {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(const std::string& what, int code) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

// One migration: the SQL that takes the schema from version - 1 to version.
struct Migration {
  int version;
  std::string sql;
};

class SqliteDb {
 public:
  // Opens (creating if needed) the database file; ":memory:" for an in-memory database.
  explicit SqliteDb(const std::string& path, int busy_timeout_ms = 10000);
  ~SqliteDb();
  SqliteDb(const SqliteDb&) = delete;
  SqliteDb& operator=(const SqliteDb&) = delete;

  // Executes one or more statements without results; throws SqliteError with the SQL's message.
  void Exec(const std::string& sql);

  // Runs fn inside BEGIN IMMEDIATE ... COMMIT; rolls back and rethrows if fn throws.
  void Transaction(const std::function<void()>& fn);

  // Schema version from PRAGMA user_version.
  int SchemaVersion();

  // Applies, in order, every migration whose version exceeds the stored one, each in its own
  // transaction together with the user_version bump. Migrations must be numbered 1, 2, 3, ...
  // A database newer than the code (stored version above the last migration) is refused.
  void Migrate(const std::vector<Migration>& migrations);

  // Journal mode reported by SQLite ("wal" for file databases).
  std::string JournalMode();

  sqlite3* handle() { return db_; }

 private:
  [[noreturn]] void Fail(const std::string& context, int rc);
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace riser::store
