// A SQLite connection for riser's durable state: WAL journal (readers never block the writer),
// a busy timeout (so SQLITE_BUSY is retried inside SQLite, not returned to callers), foreign keys
// on, and versioned schema migrations applied each in one transaction.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace riser::store {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(const std::string& what, int code) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

class SqliteDb;

// One migration: the SQL that takes the schema from version - 1 to version, then, when given, a
// conversion of the stored data that SQL alone cannot express (run in the same transaction).
struct Migration {
  Migration(int v, std::string statements, std::function<void(SqliteDb&)> convert_data = {})
      : version(v), sql(std::move(statements)), convert(std::move(convert_data)) {}

  int version;
  std::string sql;
  std::function<void(SqliteDb&)> convert;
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

  // Applies, in order, every migration whose version exceeds the stored one (its SQL, then its
  // conversion), each in its own transaction together with the user_version bump. Migrations must
  // be numbered 1, 2, 3, ... A database newer than the code (stored version above the last
  // migration) is refused.
  void Migrate(const std::vector<Migration>& migrations);

  // Journal mode reported by SQLite ("wal" for file databases).
  std::string JournalMode();

  sqlite3* handle() { return db_; }

 private:
  [[noreturn]] void Fail(const std::string& context, int rc);
  sqlite3* db_ = nullptr;
  std::string path_;
};

// A prepared statement borrowed from a StatementCache; reset and unbound when it goes. Failures
// throw SqliteError with SQLite's message and the start of the SQL.
class Stmt {
 public:
  Stmt(sqlite3* db, sqlite3_stmt* st) : db_(db), st_(st) {}
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  // Binds parameter i (from 1): nullptr, bool (0/1), integers and enums (as int64; a uint64 is
  // stored as its two's-complement int64 bits and read back the same way), floating point, or
  // text (anything convertible to const std::string&).
  template <typename T>
  Stmt& Bind(int i, const T& v) {
    int rc;
    if constexpr (std::is_same_v<T, std::nullptr_t>) {
      rc = sqlite3_bind_null(st_, i);
    } else if constexpr (std::is_same_v<T, bool>) {
      rc = sqlite3_bind_int64(st_, i, v ? 1 : 0);
    } else if constexpr (std::is_integral_v<T> || std::is_enum_v<T>) {
      rc = sqlite3_bind_int64(st_, i, static_cast<sqlite3_int64>(v));
    } else if constexpr (std::is_floating_point_v<T>) {
      rc = sqlite3_bind_double(st_, i, v);
    } else {
      const std::string& s = v;
      rc = sqlite3_bind_text(st_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    }
    if (rc != SQLITE_OK) Throw("bind", rc);
    return *this;
  }
  // Binds the values to parameters 1, 2, 3, ...
  template <typename... T>
  Stmt& BindAll(const T&... v) {
    int i = 0;
    (Bind(++i, v), ...);
    return *this;
  }
  // Steps once: true with a row, false when done.
  bool Step();
  // Steps until done.
  void Run();
  std::int64_t Int(int col) { return sqlite3_column_int64(st_, col); }
  double Dbl(int col) { return sqlite3_column_double(st_, col); }
  bool Null(int col) { return sqlite3_column_type(st_, col) == SQLITE_NULL; }
  std::string Text(int col);  // "" for NULL

 private:
  [[noreturn]] void Throw(const char* what, int rc);
  sqlite3* db_;
  sqlite3_stmt* st_;
};

// The prepared statements of one connection, by SQL text, prepared once (persistent) and
// finalized with the cache. The connection must outlive the cache.
class StatementCache {
 public:
  explicit StatementCache(SqliteDb& db) : db_(db) {}
  ~StatementCache();
  StatementCache(const StatementCache&) = delete;
  StatementCache& operator=(const StatementCache&) = delete;

  // The statement for `sql`, prepared on first use; throws SqliteError when it does not compile.
  Stmt Prepare(const std::string& sql);

 private:
  SqliteDb& db_;
  std::unordered_map<std::string, sqlite3_stmt*> cache_;
};

}  // namespace riser::store
