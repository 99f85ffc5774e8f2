#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_SQLITE_CONNECTION_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_SQLITE_CONNECTION_H_

// A thin RAII layer over one sqlite3 connection: opening, a cache of prepared statements keyed by their SQL
// text, and statuses instead of result codes. Not thread-safe: one connection is used by one thread at a time
// (the InventoryStore guards each connection with a mutex).

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <string>
#include "absl/strings/string_view.h"
#include <unordered_map>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace rackscan::inventory {

class SqliteConnection;

// A prepared statement borrowed from a connection's cache. Binding is 1-based as in SQLite. The statement is
// reset and its bindings cleared when the handle goes out of scope, so it can be reused by the next caller.
class Statement {
 public:
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& other) noexcept : connection_(other.connection_), stmt_(other.stmt_) {
    other.stmt_ = nullptr;
  }
  ~Statement();

  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, absl::string_view value);
  Statement& BindBlob(int index, const void* data, int64_t bytes);
  Statement& BindNull(int index);

  // Advances: true when a row is available, false when done, an error status otherwise (including the first
  // bind error, if any).
  absl::StatusOr<bool> Step();
  // Steps until done, then resets so the statement can be bound and run again; for statements without rows.
  absl::Status Run();
  // Resets the statement and clears its bindings (for reuse after Step()).
  void Reset();

  int64_t ColumnInt(int column) const { return sqlite3_column_int64(stmt_, column); }
  double ColumnDouble(int column) const { return sqlite3_column_double(stmt_, column); }
  std::string ColumnText(int column) const;
  std::string ColumnBlob(int column) const;
  bool ColumnIsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }

 private:
  friend class SqliteConnection;
  Statement(SqliteConnection* connection, sqlite3_stmt* stmt) : connection_(connection), stmt_(stmt) {}

  SqliteConnection* connection_;
  sqlite3_stmt* stmt_;
  int bind_error_ = SQLITE_OK;
};

class SqliteConnection {
 public:
  // Opens `path` with the given sqlite3_open_v2 flags (SQLITE_OPEN_NOMUTEX is added: callers serialise).
  // Does not read or write the file yet: SQLite opens lazily, so a foreign file is only detected by the first
  // query.
  static absl::StatusOr<std::unique_ptr<SqliteConnection>> Open(const std::string& path, int flags);
  ~SqliteConnection();
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  // Runs one or more statements without results (DDL, pragmas, BEGIN/COMMIT).
  absl::Status Exec(absl::string_view sql);
  // A cached prepared statement for `sql` (prepared on first use).
  absl::StatusOr<Statement> Prepare(const std::string& sql);
  // The single integer result of a query such as "PRAGMA user_version".
  absl::StatusOr<int64_t> QueryInt(const std::string& sql);
  // The single text result of a query such as "PRAGMA journal_mode".
  absl::StatusOr<std::string> QueryText(const std::string& sql);

  int64_t LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }
  int Changes() const { return sqlite3_changes(db_); }
  sqlite3* raw() { return db_; }

  // An error status for result code `rc`, with SQLite's message and `context`.
  absl::Status Error(int rc, absl::string_view context) const;

 private:
  explicit SqliteConnection(sqlite3* db) : db_(db) {}
  sqlite3* db_;
  std::unordered_map<std::string, sqlite3_stmt*> statements_;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_SQLITE_CONNECTION_H_
