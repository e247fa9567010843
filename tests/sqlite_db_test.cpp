#include "store/sqlite_db.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

namespace riser::store {
namespace {

std::filesystem::path TempDbPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("riser_sqlite_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir / "riser.db";
}

int CountRows(SqliteDb& db, const std::string& table) {
  sqlite3_stmt* st = nullptr;
  const std::string sql = "SELECT COUNT(*) FROM " + table;
  EXPECT_EQ(sqlite3_prepare_v2(db.handle(), sql.c_str(), -1, &st, nullptr), SQLITE_OK);
  EXPECT_EQ(sqlite3_step(st), SQLITE_ROW);
  const int n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  return n;
}

TEST(SqliteStore, FileDatabaseUsesWriteAheadLog) {
  SqliteDb db(TempDbPath("wal").string());
  EXPECT_EQ(db.JournalMode(), "wal");
}

TEST(SqliteStore, MigrationsApplyInOrderAndOnlyOnce) {
  const auto path = TempDbPath("migrate").string();
  const std::vector<Migration> v1 = {{1, "CREATE TABLE a (x INTEGER)"}};
  const std::vector<Migration> v2 = {{1, "CREATE TABLE a (x INTEGER)"},
                                     {2, "CREATE TABLE b (y INTEGER)"}};
  {
    SqliteDb db(path);
    db.Migrate(v1);
    EXPECT_EQ(db.SchemaVersion(), 1);
    db.Exec("INSERT INTO a VALUES (7)");
  }
  {
    SqliteDb db(path);  // reopening applies only migration 2 and keeps the row in a
    db.Migrate(v2);
    EXPECT_EQ(db.SchemaVersion(), 2);
    EXPECT_EQ(CountRows(db, "a"), 1);
    EXPECT_EQ(CountRows(db, "b"), 0);
  }
  {
    SqliteDb db(path);  // an older program must not touch a newer database
    EXPECT_THROW(db.Migrate(v1), SqliteError);
  }
}

TEST(SqliteStore, FailedTransactionLeavesNothingBehind) {
  SqliteDb db(TempDbPath("rollback").string());
  db.Migrate({{1, "CREATE TABLE a (x INTEGER NOT NULL)"}});
  db.Transaction([&] { db.Exec("INSERT INTO a VALUES (1)"); });
  EXPECT_THROW(db.Transaction([&] {
    db.Exec("INSERT INTO a VALUES (2)");
    db.Exec("INSERT INTO a VALUES (NULL)");  // violates NOT NULL: the whole transaction goes
  }),
               SqliteError);
  EXPECT_EQ(CountRows(db, "a"), 1);
}

TEST(SqliteStore, FailedMigrationKeepsTheOldVersion) {
  SqliteDb db(TempDbPath("badmigration").string());
  EXPECT_THROW(db.Migrate({{1, "CREATE TABLE a (x INTEGER)"}, {2, "CREATE TABLE oops ("}}),
               SqliteError);
  EXPECT_EQ(db.SchemaVersion(), 1);
}

// A migration's conversion runs after its SQL in the same transaction: its rows land with the
// version bump, and a conversion that throws takes the migration's SQL back with it.
TEST(SqliteStore, MigrationConversionRunsInTheMigrationsTransaction) {
  SqliteDb db(TempDbPath("convert").string());
  db.Migrate({{1, "CREATE TABLE a (x INTEGER)"},
              {2, "CREATE TABLE b (y INTEGER)", [](SqliteDb& d) {
                 StatementCache st(d);
                 st.Prepare("INSERT INTO b VALUES (?)").BindAll(5).Run();
               }}});
  EXPECT_EQ(db.SchemaVersion(), 2);
  EXPECT_EQ(CountRows(db, "b"), 1);
  EXPECT_THROW(db.Migrate({{1, "CREATE TABLE a (x INTEGER)"},
                           {2, "CREATE TABLE b (y INTEGER)"},
                           {3, "CREATE TABLE c (z INTEGER)",
                            [](SqliteDb&) { throw std::runtime_error("conversion failed"); }}}),
               std::runtime_error);
  EXPECT_EQ(db.SchemaVersion(), 2);
  EXPECT_THROW(db.Exec("SELECT z FROM c"), SqliteError);  // table c went with the rollback
}

}  // namespace
}  // namespace riser::store
