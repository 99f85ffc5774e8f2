#include "services/inventory_mapping/store/inventory_store.h"

#include <fcntl.h>
#include <sched.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <thread>
#include <utility>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/vehicle_id.h"
#include "services/inventory_mapping/store/inventory_schema.h"
#include "services/inventory_mapping/store/sqlite_connection.h"
#include "services/inventory_mapping/store/warehouse_layout.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "object point blobs are packed little-endian float32");

namespace rackscan::inventory {
namespace {

constexpr int32_t kDefaultSessionPageSize = 50;
constexpr int32_t kDefaultItemPageSize = 100;
constexpr int kMaxReaderConnections = 64;
constexpr size_t kMaxVehiclesPerSession = 256;
constexpr double kMaxAbsCoordinateM = 1.0e5;
// The longest side a layout location may have, metres: a storage slot or bay. The layout's location index
// fills a 2 m grid over each location, and a location 20 km long exhausted the memory (found in review).
constexpr double kMaxLocationSideM = 100.0;
constexpr size_t kFloatsPerPoint = 3;

using Binding = std::variant<int64_t, double, std::string>;

// The cores this process may run on: the hardware threads, fewer when the affinity mask or a cgroup v2 CPU
// quota (a container's CPU limit, /sys/fs/cgroup/cpu.max "quota period") allows fewer. At least 1.
int AvailableCores() {
  int cores = static_cast<int>(std::thread::hardware_concurrency());
  cpu_set_t affinity;
  CPU_ZERO(&affinity);
  if (sched_getaffinity(0, sizeof(affinity), &affinity) == 0) {
    const int allowed = CPU_COUNT(&affinity);
    if (allowed > 0 && (cores <= 0 || allowed < cores)) cores = allowed;
  }
  std::ifstream cpu_max("/sys/fs/cgroup/cpu.max");
  std::string quota;
  double period_us = 0.0;
  if (cpu_max >> quota >> period_us && quota != "max" && period_us > 0.0) {
    const double quota_us = std::strtod(quota.c_str(), nullptr);
    if (quota_us > 0.0) {
      const int limited = static_cast<int>(std::ceil(quota_us / period_us));
      if (cores <= 0 || limited < cores) cores = limited;
    }
  }
  return std::max(cores, 1);
}

void BindAll(Statement& statement, const std::vector<Binding>& bindings) {
  for (size_t i = 0; i < bindings.size(); ++i) {
    const int index = static_cast<int>(i) + 1;
    if (const auto* v = std::get_if<int64_t>(&bindings[i])) statement.Bind(index, *v);
    else if (const auto* d = std::get_if<double>(&bindings[i])) statement.Bind(index, *d);
    else statement.Bind(index, absl::string_view(std::get<std::string>(bindings[i])));
  }
}

// Appends " AND column = ?" or a prefix range for one code match.
void AppendCodeCondition(const char* column, const CodeMatch& match, std::string* sql, std::vector<Binding>* binds) {
  if (!match.prefix) {
    absl::StrAppend(sql, " AND ", column, " = ?");
    binds->push_back(match.value);
    return;
  }
  if (match.value.empty()) return;
  absl::StrAppend(sql, " AND ", column, " >= ?");
  binds->push_back(match.value);
  const std::string upper = PrefixUpperBound(match.value);
  if (!upper.empty()) {
    absl::StrAppend(sql, " AND ", column, " < ?");
    binds->push_back(upper);
  }
}

// Conditions on the code columns present in a table (`columns` level: 0 zone, 1 +rack, 2 +location).
void AppendFilterConditions(const ItemFilter& filter, std::string* sql, std::vector<Binding>* binds) {
  if (filter.zone) AppendCodeCondition("zone", *filter.zone, sql, binds);
  if (filter.rack) AppendCodeCondition("rack", *filter.rack, sql, binds);
  if (filter.location) AppendCodeCondition("location_code", *filter.location, sql, binds);
  if (filter.min_confidence) {
    absl::StrAppend(sql, " AND confidence >= ?");
    binds->push_back(*filter.min_confidence);
  }
}

// A read transaction on a reader connection: the statements run while it is open read one snapshot, whatever
// the writer commits meanwhile. It ends when it goes out of scope.
class ReadTransaction {
 public:
  explicit ReadTransaction(SqliteConnection& connection) : connection_(connection) {}
  ~ReadTransaction() {
    if (open_) connection_.Exec("COMMIT").IgnoreError();
  }
  absl::Status Begin() {
    absl::Status status = connection_.Exec("BEGIN");
    open_ = status.ok();
    return status;
  }

 private:
  SqliteConnection& connection_;
  bool open_ = false;
};

// Runs a count query whose rows are (group key, count) and adds each row's count to counts[key].
absl::Status AddGroupedCounts(SqliteConnection& connection, const std::string& sql, const std::vector<Binding>& binds,
                              std::map<std::string, int64_t>* counts) {
  absl::StatusOr<Statement> statement = connection.Prepare(sql);
  if (!statement.ok()) return statement.status();
  BindAll(*statement, binds);
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
    (*counts)[statement->ColumnText(0)] += statement->ColumnInt(1);
  }
}

// CountItems with min_confidence and no location term, grouped by group_column (zone, rack or none): the
// confidence bands above the threshold's band from the band counts (schema v3), plus the items of the
// threshold's own band at or above it, read from an item index alone (the planner takes the rack or zone
// index when the filter names one). An item's band is CAST(confidence * 100 AS INTEGER) in the triggers
// (inventory_schema.cc) and here alike, so the two parts split the items exactly.
//
// A threshold on a band edge needs no item at all: when the largest double below the threshold falls in a
// lower band than the threshold, then (the band being monotone in the confidence) an item is at or above the
// threshold exactly when its band is at or above the threshold's band, and the band counts alone answer.
// Most whole hundredths, the thresholds people write (0.9, 0.5, 0.75), are on an edge; some are not (0.29 * 100
// is just under 29 in binary, so 0.29 shares band 28 with the doubles below it; 0.57 likewise), nor is 0.905,
// nor 0 (the largest double below 0 truncates to band 0 too). Those take the two parts.
absl::StatusOr<CountResult> CountByConfidenceBand(SqliteConnection& connection, int64_t session_key,
                                                  const char* group_column, const ItemFilter& filter) {
  // An item of band b has confidence * 100 < b + 1; the bound only narrows the index range, the band test
  // decides, so it keeps a margin far above rounding.
  constexpr double kBandsPerUnit = 100.0;
  constexpr double kBandEdgeMargin = 1e-9;
  const double threshold = *filter.min_confidence;
  const double own_band_end = (std::floor(threshold * kBandsPerUnit) + 1.0) / kBandsPerUnit + kBandEdgeMargin;
  ItemFilter codes = filter;
  codes.min_confidence.reset();
  const bool rack_level = (group_column != nullptr && std::string_view(group_column) == "rack") || filter.rack;
  const std::string group = group_column == nullptr ? "''" : group_column;
  const std::string group_by = group_column == nullptr ? "" : absl::StrCat(" GROUP BY +", group_column);

  // The same double arithmetic as SQLite's CAST(x * 100 AS INTEGER): IEEE products, truncation toward zero.
  const auto band_of = [](double confidence) { return static_cast<int64_t>(confidence * kBandsPerUnit); };
  const bool on_band_edge =
      band_of(std::nextafter(threshold, -std::numeric_limits<double>::infinity())) < band_of(threshold);

  std::string bands_where = absl::StrCat(" WHERE session_key = ? AND band ", on_band_edge ? ">=" : ">",
                                         " CAST(? * 100 AS INTEGER)");
  std::vector<Binding> bands_binds = {session_key, threshold};
  AppendFilterConditions(codes, &bands_where, &bands_binds);
  std::string own_band_where =
      " WHERE session_key = ? AND confidence >= ? AND confidence < ? AND "
      "CAST(confidence * 100 AS INTEGER) = CAST(? * 100 AS INTEGER)";
  std::vector<Binding> own_band_binds = {session_key, threshold, own_band_end, threshold};
  AppendFilterConditions(codes, &own_band_where, &own_band_binds);

  // One snapshot for both parts: an item whose band changes between them would otherwise be counted in both
  // or in neither.
  ReadTransaction snapshot(connection);
  absl::Status status = snapshot.Begin();
  if (!status.ok()) return status;
  std::map<std::string, int64_t> counts;
  status = AddGroupedCounts(
      connection,
      absl::StrCat("SELECT ", group, ", SUM(n) FROM ", rack_level ? "rack_band_counts" : "zone_band_counts",
                   bands_where, group_by),
      bands_binds, &counts);
  if (status.ok() && !on_band_edge) {
    status = AddGroupedCounts(connection,
                              absl::StrCat("SELECT ", group, ", COUNT(*) FROM items", own_band_where, group_by),
                              own_band_binds, &counts);
  }
  if (!status.ok()) return status;
  CountResult result;
  for (const auto& [group_key, count] : counts) {  // std::map: sorted by key
    if (group_column != nullptr && count <= 0) continue;
    result.counts.push_back({group_key, static_cast<uint64_t>(std::max<int64_t>(0, count))});
    result.total += result.counts.back().count;
  }
  if (group_column == nullptr && result.counts.empty()) result.counts.push_back({"", 0});
  return result;
}

absl::Status CheckCuboidRecord(const Cuboid& cuboid, absl::string_view what) {
  if (!cuboid.center_m.allFinite() || cuboid.center_m.cwiseAbs().maxCoeff() > kMaxAbsCoordinateM) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": the cuboid centre must be finite and within ", kMaxAbsCoordinateM, " m"));
  }
  if (!cuboid.size_m.allFinite() || cuboid.size_m.minCoeff() < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": the cuboid size must be finite and >= 0 (metres)"));
  }
  if (!std::isfinite(cuboid.yaw_rad)) return absl::InvalidArgumentError(absl::StrCat(what, ": yaw must be finite"));
  return absl::OkStatus();
}

// The shortest decimal that reads back as `value`: an exported confidence compares with a threshold as the
// stored one does (with 4 decimals, 0.89996 was written 0.9000, which a WMS counted at min_confidence 0.9 while
// CountItems did not; found in review). Metres and radians keep their fixed decimals.
std::string RoundTripDecimal(double value) {
  char buffer[32];
  const std::to_chars_result written = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, written.ptr);
}

absl::Status CheckConfidence(double confidence, absl::string_view what) {
  if (!std::isfinite(confidence) || confidence < 0.0 || confidence > 1.0) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": confidence ", confidence, " is outside [0, 1]"));
  }
  return absl::OkStatus();
}

absl::Status CheckVehicleId(absl::string_view vehicle_id, absl::string_view what, bool allow_empty) {
  if (vehicle_id.empty() && allow_empty) return absl::OkStatus();
  // Sensing's rule: an id it would never admit could never feed a session (until 2026-12-25 the store took
  // [A-Za-z0-9_.-]{1,64}, so "AGV_1" started a session that no frame could reach; found in review).
  if (!IsValidVehicleId(vehicle_id)) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", InvalidVehicleIdMessage(vehicle_id)));
  }
  return absl::OkStatus();
}

// Ids of items and uncertain areas lie within +-kMaxIdMagnitude, so that one more than a magnitude (the
// session's next id, schema v5) cannot overflow.
constexpr int64_t kMaxIdMagnitude = int64_t{1} << 62;

absl::Status CheckId(int64_t id, absl::string_view what) {
  if (id > kMaxIdMagnitude || id < -kMaxIdMagnitude) {
    return absl::InvalidArgumentError(absl::StrCat(what, " ", id, ": ids must lie within +-2^62"));
  }
  return absl::OkStatus();
}

// The larger of `next` and one more than the largest id magnitude among `records`.
template <typename Range, typename IdOf>
int64_t NextIdAfter(const Range& records, IdOf id_of, int64_t next) {
  for (const auto& record : records) next = std::max(next, std::abs(id_of(record)) + 1);
  return next;
}

absl::Status ValidateBatch(const FrameBatch& batch) {
  for (int64_t id : batch.delete_item_ids) {
    if (absl::Status status = CheckId(id, "deleted item"); !status.ok()) return status;
  }
  for (int64_t id : batch.delete_uncertain_area_ids) {
    if (absl::Status status = CheckId(id, "deleted uncertain area"); !status.ok()) return status;
  }
  for (const ItemRecord& item : batch.upsert_items) {
    const std::string what = absl::StrCat("item ", item.object_id);
    absl::Status status = CheckId(item.object_id, "item");
    if (status.ok()) status = CheckCuboidRecord(item.cuboid, what);
    if (status.ok()) status = CheckConfidence(item.confidence, what);
    if (status.ok()) status = CheckVehicleId(item.vehicle_id, what, /*allow_empty=*/true);
    if (!status.ok()) return status;
    if (item.last_seen < item.first_seen) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": last_seen is before first_seen"));
    }
  }
  for (const UncertainAreaRecord& area : batch.upsert_uncertain_areas) {
    const std::string what = absl::StrCat("uncertain area ", area.area_id);
    absl::Status status = CheckId(area.area_id, "uncertain area");
    if (status.ok()) status = CheckCuboidRecord(area.cuboid, what);
    if (status.ok()) status = CheckConfidence(area.confidence, what);
    if (status.ok()) status = CheckVehicleId(area.vehicle_id, what, /*allow_empty=*/true);
    if (!status.ok()) return status;
    if (area.kind != UncertaintyKind::kDetection && area.kind != UncertaintyKind::kPosition) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": unknown uncertainty kind"));
    }
  }
  for (const ObjectPoints& points : batch.object_points) {
    if (!std::isfinite(points.voxel_size_m) || points.voxel_size_m < 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat("points of object ", points.object_id, ": voxel_size_m must be finite and >= 0"));
    }
    for (const Eigen::Vector3f& p : points.points_m) {
      if (!p.allFinite()) {
        return absl::InvalidArgumentError(absl::StrCat("points of object ", points.object_id, ": non-finite point"));
      }
    }
  }
  for (const PoseSample& pose : batch.poses) {
    absl::Status status = CheckVehicleId(pose.vehicle_id, "pose sample", /*allow_empty=*/false);
    if (!status.ok()) return status;
    if (!std::isfinite(pose.pose.x_m) || !std::isfinite(pose.pose.y_m) || !std::isfinite(pose.pose.yaw_rad)) {
      return absl::InvalidArgumentError(absl::StrCat("pose sample of '", pose.vehicle_id, "' is not finite"));
    }
  }
  return absl::OkStatus();
}

// Reads the 7 cuboid columns starting at `first`.
Cuboid ReadCuboid(const Statement& row, int first) {
  Cuboid cuboid;
  cuboid.center_m = Eigen::Vector3d(row.ColumnDouble(first), row.ColumnDouble(first + 1), row.ColumnDouble(first + 2));
  cuboid.size_m =
      Eigen::Vector3d(row.ColumnDouble(first + 3), row.ColumnDouble(first + 4), row.ColumnDouble(first + 5));
  cuboid.yaw_rad = row.ColumnDouble(first + 6);
  return cuboid;
}

void BindCuboid(Statement& statement, int first, const Cuboid& cuboid) {
  for (int i = 0; i < 3; ++i) statement.Bind(first + i, cuboid.center_m[i]);
  for (int i = 0; i < 3; ++i) statement.Bind(first + 3 + i, cuboid.size_m[i]);
  statement.Bind(first + 6, cuboid.yaw_rad);
}

constexpr char kItemColumns[] =
    "object_id, cx, cy, cz, length, width, height, yaw, confidence, observations, first_seen_ns, last_seen_ns, "
    "vehicle_id, location_code, rack, zone";

ItemRecord ReadItem(const Statement& row, const std::string& session_name) {
  ItemRecord item;
  item.object_id = row.ColumnInt(0);
  item.cuboid = ReadCuboid(row, 1);
  item.confidence = row.ColumnDouble(8);
  item.observations = static_cast<uint32_t>(row.ColumnInt(9));
  item.first_seen = absl::FromUnixNanos(row.ColumnInt(10));
  item.last_seen = absl::FromUnixNanos(row.ColumnInt(11));
  item.vehicle_id = row.ColumnText(12);
  item.location_code = row.ColumnText(13);
  item.rack = row.ColumnText(14);
  item.zone = row.ColumnText(15);
  item.name = absl::StrCat(session_name, "/items/", item.object_id);
  return item;
}

constexpr char kAreaColumns[] = "area_id, cx, cy, cz, length, width, height, yaw, kind, confidence, vehicle_id, "
                                "last_seen_ns";

UncertainAreaRecord ReadArea(const Statement& row, const std::string& session_name) {
  UncertainAreaRecord area;
  area.area_id = row.ColumnInt(0);
  area.cuboid = ReadCuboid(row, 1);
  area.kind = static_cast<UncertaintyKind>(row.ColumnInt(8));
  area.confidence = row.ColumnDouble(9);
  area.vehicle_id = row.ColumnText(10);
  area.last_seen = absl::FromUnixNanos(row.ColumnInt(11));
  area.name = absl::StrCat(session_name, "/uncertainAreas/", area.area_id);
  return area;
}

std::string Rfc3339(absl::Time time) { return absl::FormatTime(absl::RFC3339_full, time, absl::UTCTimeZone()); }

nlohmann::json CuboidJson(const Cuboid& cuboid) {
  return {{"center", {cuboid.center_m.x(), cuboid.center_m.y(), cuboid.center_m.z()}},
          {"size", {cuboid.size_m.x(), cuboid.size_m.y(), cuboid.size_m.z()}},
          {"yaw", cuboid.yaw_rad}};
}

// A transaction on the writer; rolled back unless committed.
class WriteTransaction {
 public:
  explicit WriteTransaction(SqliteConnection& connection) : connection_(connection) {}
  ~WriteTransaction() {
    if (open_) connection_.Exec("ROLLBACK").IgnoreError();
  }
  absl::Status Begin() {
    absl::Status status = connection_.Exec("BEGIN IMMEDIATE");
    open_ = status.ok();
    return status;
  }
  absl::Status Commit() {
    absl::Status status = connection_.Exec("COMMIT");
    if (status.ok()) open_ = false;
    return status;
  }

 private:
  SqliteConnection& connection_;
  bool open_ = false;
};

absl::Status Refuse(const std::string& path, absl::string_view why) {
  return absl::FailedPreconditionError(absl::StrCat(
      "refusing to use '", path, "' as the inventory database: ", why,
      ". The file was not modified; point the service at a new path or restore the right file."));
}

}  // namespace

class InventoryStore::ReaderPool {
 public:
  // Before the first Acquire.
  void Add(std::unique_ptr<SqliteConnection> connection) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(connection.get());
    connections_.push_back(std::move(connection));
  }

  // A free connection, unless others queue before this caller; else waits in line. Waiters sleep, so the
  // reads running are never preempted by queued ones, and a released connection goes to the longest waiter.
  SqliteConnection* Acquire() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!free_.empty() && waiters_.empty()) {
      SqliteConnection* connection = free_.back();
      free_.pop_back();
      return connection;
    }
    // Shared with the release that serves it, which notifies after unlocking (so the waiter wakes to a free
    // mutex) and may do so after this call has returned.
    const auto waiter = std::make_shared<Waiter>();
    waiters_.push_back(waiter);
    waiter->handed_over.wait(lock, [&waiter] { return waiter->connection != nullptr; });
    return waiter->connection;
  }

  void Release(SqliteConnection* connection) {
    std::shared_ptr<Waiter> first;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (waiters_.empty()) {
        free_.push_back(connection);
        return;
      }
      first = std::move(waiters_.front());
      waiters_.pop_front();
      first->connection = connection;
    }
    first->handed_over.notify_one();
  }

 private:
  struct Waiter {
    std::condition_variable handed_over;
    SqliteConnection* connection = nullptr;  // set, under mutex_, by the release that serves this waiter
  };

  std::vector<std::unique_ptr<SqliteConnection>> connections_;
  std::mutex mutex_;
  std::vector<SqliteConnection*> free_;           // guarded by mutex_; empty whenever waiters_ is not
  std::deque<std::shared_ptr<Waiter>> waiters_;  // guarded by mutex_; first come, first served
};

class InventoryStore::ReaderLease {
 public:
  explicit ReaderLease(ReaderPool* pool) : pool_(pool), connection_(pool->Acquire()) {}
  ReaderLease(const ReaderLease&) = delete;
  ReaderLease& operator=(const ReaderLease&) = delete;
  ~ReaderLease() { pool_->Release(connection_); }
  SqliteConnection& connection() { return *connection_; }

 private:
  ReaderPool* pool_;
  SqliteConnection* connection_;
};

InventoryStore::InventoryStore(std::string path, InventoryStoreOptions options)
    : path_(std::move(path)), options_(options) {}

InventoryStore::~InventoryStore() = default;

absl::StatusOr<std::unique_ptr<InventoryStore>> InventoryStore::Open(const std::string& path) {
  return Open(path, InventoryStoreOptions{});
}

absl::StatusOr<std::unique_ptr<InventoryStore>> InventoryStore::Open(const std::string& path,
                                                                     const InventoryStoreOptions& options) {
  if (path.empty() || path == ":memory:" || path.rfind("file:", 0) == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the inventory database path must be a plain file path, got '", path, "'"));
  }
  if (options.reader_connections < 0 || options.reader_connections > kMaxReaderConnections) {
    return absl::InvalidArgumentError(absl::StrCat("reader_connections must be 0 (one per available core) or in 1..",
                                                   kMaxReaderConnections, ", got ", options.reader_connections));
  }
  if (options.bulk_reader_connections < 1 || options.bulk_reader_connections > kMaxReaderConnections) {
    return absl::InvalidArgumentError(absl::StrCat("bulk_reader_connections must be in 1..", kMaxReaderConnections,
                                                   ", got ", options.bulk_reader_connections));
  }
  if (options.busy_timeout < absl::ZeroDuration()) return absl::InvalidArgumentError("busy_timeout must be >= 0");
  std::unique_ptr<InventoryStore> store(new InventoryStore(path, options));
  absl::Status status = store->Initialize();
  if (!status.ok()) return status;
  return store;
}

absl::StatusOr<int64_t> InventoryStore::InspectExistingFile(SqliteConnection& connection) {
  absl::StatusOr<int64_t> objects = connection.QueryInt("SELECT COUNT(*) FROM sqlite_schema");
  if (absl::IsUnavailable(objects.status())) {
    return absl::UnavailableError(absl::StrCat("'", path_, "' is locked by another program (",
                                               objects.status().message(),
                                               "); the file was not modified: stop that program, or try again"));
  }
  if (!objects.ok()) {
    // Only what SQLite calls not a database or corrupt is called so: a healthy file that cannot be read here (a
    // folder the service may not write, so no WAL index can be made) must not read as one to replace (found in
    // review).
    const int primary_code = sqlite3_extended_errcode(connection.raw()) & 0xff;
    if (primary_code != SQLITE_NOTADB && primary_code != SQLITE_CORRUPT) {
      return absl::FailedPreconditionError(absl::StrCat(
          "cannot read '", path_, "' (", objects.status().message(),
          "): the service needs to read and write the file and its folder; the file was not modified"));
    }
    return Refuse(path_, absl::StrCat("it is not an SQLite database or it is corrupt (", objects.status().message(),
                                      ")"));
  }
  absl::StatusOr<int64_t> application_id = connection.QueryInt("PRAGMA application_id");
  if (!application_id.ok()) return Refuse(path_, application_id.status().message());
  absl::StatusOr<int64_t> has_schema_table =
      connection.QueryInt("SELECT COUNT(*) FROM sqlite_schema WHERE type = 'table' AND name = 'rackscan_schema'");
  if (!has_schema_table.ok()) return Refuse(path_, has_schema_table.status().message());
  int64_t version = 0;
  if (*has_schema_table == 0) {
    if (*objects > 0 || (*application_id != 0 && *application_id != kSqliteApplicationId)) {
      std::vector<std::string> tables;
      absl::StatusOr<Statement> list =
          connection.Prepare("SELECT name FROM sqlite_schema WHERE type = 'table' ORDER BY name LIMIT 5");
      if (list.ok()) {
        while (true) {
          absl::StatusOr<bool> row = list->Step();
          if (!row.ok() || !*row) break;
          tables.push_back(list->ColumnText(0));
        }
      }
      return Refuse(path_, absl::StrCat("it is an SQLite database of another application (no rackscan_schema table; "
                                        "its tables include: ",
                                        tables.empty() ? "none" : absl::StrJoin(tables, ", "), ")"));
    }
  } else {
    absl::StatusOr<Statement> schema = connection.Prepare("SELECT application, version FROM rackscan_schema WHERE id = 1");
    if (!schema.ok()) return Refuse(path_, absl::StrCat("its rackscan_schema table is malformed (", schema.status().message(), ")"));
    absl::StatusOr<bool> row = schema->Step();
    if (!row.ok() || !*row) return Refuse(path_, "its rackscan_schema table has no row");
    const std::string application = schema->ColumnText(0);
    version = schema->ColumnInt(1);
    if (application != kSchemaApplication) {
      return Refuse(path_, absl::StrCat("it belongs to application '", application, "', not '", kSchemaApplication, "'"));
    }
    if (version > kCurrentSchemaVersion) {
      return Refuse(path_, absl::StrCat("it has schema version ", version, ", newer than version ",
                                        kCurrentSchemaVersion, " that this build knows; upgrade rackscan"));
    }
    if (version < 1) return Refuse(path_, absl::StrCat("its schema version ", version, " is invalid"));
    if (options_.check_integrity_on_open) {
      absl::StatusOr<std::string> check = connection.QueryText("PRAGMA quick_check");
      if (!check.ok() || *check != "ok") {
        return Refuse(path_, absl::StrCat("it failed the integrity check (",
                                          check.ok() ? *check : std::string(check.status().message()), ")"));
      }
    }
  }

  return version;
}

// An exclusive advisory lock (flock) on `<database>.lock`, held for the store's life: one process writes a
// database. SQLite's own locks only serialise transactions, so two services on one file used to resume the same
// session and write over each other's rows (found in review, 2026-12-25).
class InventoryStore::WriterLock {
 public:
  static absl::StatusOr<std::unique_ptr<WriterLock>> Acquire(const std::string& database_path) {
    // Next to the file itself, symbolic links resolved: two paths to one database take one lock (SQLite follows
    // the links too; found in review).
    std::error_code resolve_error;
    const std::filesystem::path resolved = std::filesystem::weakly_canonical(database_path, resolve_error);
    const std::string lock_path = (resolve_error ? database_path : resolved.string()) + ".lock";
    const int fd = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      return absl::FailedPreconditionError(absl::StrCat("cannot open the lock file '", lock_path, "' (",
                                                        std::strerror(errno),
                                                        "): the database's folder must be writable"));
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      char holder[32] = {};
      const ssize_t read_bytes = pread(fd, holder, sizeof(holder) - 1, 0);
      close(fd);
      if (error != EWOULDBLOCK) {
        return absl::FailedPreconditionError(
            absl::StrCat("cannot lock '", lock_path, "' (", std::strerror(error), ")"));
      }
      const std::string pid = read_bytes > 0 ? std::string(holder, static_cast<size_t>(read_bytes)) : "unknown";
      return absl::FailedPreconditionError(absl::StrCat(
          "'", database_path, "' is in use by another process (pid ", absl::StripAsciiWhitespace(pid), " holds '",
          lock_path, "'): stop it, or give this service another database_path"));
    }
    // The pid only serves another opener's message; the lock holds without it.
    const std::string pid = absl::StrCat(getpid(), "\n");
    const bool recorded = ftruncate(fd, 0) == 0 && pwrite(fd, pid.data(), pid.size(), 0) ==
                                                      static_cast<ssize_t>(pid.size());
    (void)recorded;
    return std::unique_ptr<WriterLock>(new WriterLock(fd));
  }
  ~WriterLock() { close(fd_); }  // Releases the lock.
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;

 private:
  explicit WriterLock(int fd) : fd_(fd) {}
  const int fd_;
};

absl::Status InventoryStore::Initialize() {
  absl::StatusOr<std::unique_ptr<WriterLock>> lock = WriterLock::Acquire(path_);
  if (!lock.ok()) return lock.status();
  writer_lock_ = std::move(*lock);
  const int busy_ms = static_cast<int>(absl::ToInt64Milliseconds(options_.busy_timeout));

  // Inspected through a read-only connection before anything opens the file for writing: a read-only
  // connection neither rolls back another program's hot journal nor checkpoints and deletes its WAL when it
  // closes, so a refused file keeps every byte (the writer connection did both; found in review, 2026-12-25).
  int64_t version = 0;
  std::error_code fs_error;
  const bool has_content = std::filesystem::is_regular_file(path_, fs_error) &&
                           std::filesystem::file_size(path_, fs_error) > 0 && !fs_error;
  if (has_content) {
    const std::string journal_path = path_ + "-journal";
    if (std::filesystem::exists(journal_path, fs_error) && std::filesystem::file_size(journal_path, fs_error) > 0 &&
        !fs_error) {
      return Refuse(path_, absl::StrCat("it has a rollback journal '", journal_path,
                                        "', left by a program that stopped while writing it (rackscan keeps a WAL, "
                                        "never a rollback journal): open the file with that program first"));
    }
    absl::StatusOr<std::unique_ptr<SqliteConnection>> inspector = SqliteConnection::Open(path_, SQLITE_OPEN_READONLY);
    if (!inspector.ok()) return Refuse(path_, absl::StrCat("it cannot be opened (", inspector.status().message(), ")"));
    sqlite3_busy_timeout((*inspector)->raw(), busy_ms);
    absl::StatusOr<int64_t> inspected = InspectExistingFile(**inspector);
    if (!inspected.ok()) return inspected.status();
    version = *inspected;
  }

  absl::StatusOr<std::unique_ptr<SqliteConnection>> writer =
      SqliteConnection::Open(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (!writer.ok()) return writer.status();
  writer_ = std::move(*writer);
  sqlite3_busy_timeout(writer_->raw(), busy_ms);
  // SQLite opens a file it may not write read-only without an error, and a current file needs no write to open:
  // the service would resume its session and then drop every batch.
  if (sqlite3_db_readonly(writer_->raw(), "main") == 1) {
    return Refuse(path_, "it is read-only (file permissions, an immutable attribute or a read-only mount): the "
                         "service must be able to write it");
  }

  absl::StatusOr<std::string> journal = writer_->QueryText("PRAGMA journal_mode = WAL");
  if (!journal.ok()) return journal.status();
  if (*journal != "wal") {
    return absl::FailedPreconditionError(
        absl::StrCat("'", path_, "' cannot use the WAL journal (journal_mode is '", *journal,
                     "'); is it on a network file system?"));
  }
  absl::Status status = writer_->Exec("PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;");
  if (!status.ok()) return status;

  for (const Migration& migration : Migrations()) {
    if (migration.to_version <= version) continue;
    WriteTransaction transaction(*writer_);
    status = transaction.Begin();
    if (!status.ok()) return status;
    // Another process may have migrated between the inspection and BEGIN IMMEDIATE.
    absl::StatusOr<int64_t> current = writer_->QueryInt(
        "SELECT COUNT(*) FROM sqlite_schema WHERE type = 'table' AND name = 'rackscan_schema'");
    if (!current.ok()) return current.status();
    if (*current > 0) {
      absl::StatusOr<int64_t> now_version = writer_->QueryInt("SELECT version FROM rackscan_schema WHERE id = 1");
      if (!now_version.ok()) return now_version.status();
      if (*now_version >= migration.to_version) {
        version = *now_version;
        continue;
      }
    }
    status = writer_->Exec(migration.sql);
    if (!status.ok()) {
      return absl::InternalError(absl::StrCat("migrating '", path_, "' to schema version ", migration.to_version,
                                              " failed (the file is unchanged): ", status.message()));
    }
    status = writer_->Exec(absl::StrCat("UPDATE rackscan_schema SET version = ", migration.to_version,
                                        "; PRAGMA application_id = ", kSqliteApplicationId,
                                        "; PRAGMA user_version = ", migration.to_version, ";"));
    if (!status.ok()) return status;
    status = transaction.Commit();
    if (!status.ok()) return status;
    version = migration.to_version;
  }

  const int query_connections = options_.reader_connections == 0
                                    ? std::min(AvailableCores(), kMaxReaderConnections)
                                    : options_.reader_connections;
  query_readers_ = std::make_unique<ReaderPool>();
  bulk_readers_ = std::make_unique<ReaderPool>();
  for (const auto& [pool, count] : {std::pair{query_readers_.get(), query_connections},
                                    std::pair{bulk_readers_.get(), options_.bulk_reader_connections}}) {
    for (int i = 0; i < count; ++i) {
      absl::StatusOr<std::unique_ptr<SqliteConnection>> reader = SqliteConnection::Open(path_, SQLITE_OPEN_READONLY);
      if (!reader.ok()) return reader.status();
      sqlite3_busy_timeout((*reader)->raw(), busy_ms);
      pool->Add(std::move(*reader));
    }
  }
  return absl::OkStatus();
}

InventoryStore::ReaderLease InventoryStore::AcquireReader() { return ReaderLease(query_readers_.get()); }

InventoryStore::ReaderLease InventoryStore::AcquireBulkReader() { return ReaderLease(bulk_readers_.get()); }

absl::StatusOr<int> InventoryStore::SchemaVersion() {
  ReaderLease reader = AcquireReader();
  absl::StatusOr<int64_t> version = reader.connection().QueryInt("SELECT version FROM rackscan_schema WHERE id = 1");
  if (!version.ok()) return version.status();
  return static_cast<int>(*version);
}

// ---- Sessions ----

absl::StatusOr<InventoryStore::SessionKey> InventoryStore::LookUpSession(SqliteConnection& connection,
                                                                         absl::string_view name) {
  absl::StatusOr<SessionName> parsed = ParseSessionName(name);
  if (!parsed.ok()) return parsed.status();
  absl::StatusOr<Statement> statement =
      connection.Prepare("SELECT session_key, state FROM sessions WHERE warehouse = ? AND session_id = ?");
  if (!statement.ok()) return statement.status();
  statement->Bind(1, absl::string_view(parsed->warehouse)).Bind(2, absl::string_view(parsed->session_id));
  absl::StatusOr<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat("session '", name, "' does not exist"));
  return SessionKey{statement->ColumnInt(0), *parsed, static_cast<SessionState>(statement->ColumnInt(1))};
}

absl::StatusOr<SessionRecord> InventoryStore::ReadSession(SqliteConnection& connection, int64_t session_key) {
  absl::StatusOr<Statement> statement = connection.Prepare(
      "SELECT warehouse, session_id, zone, state, start_ns, end_ns, counted_items, uncertain_areas, next_item_id, "
      "next_area_id FROM sessions WHERE session_key = ?");
  if (!statement.ok()) return statement.status();
  statement->Bind(1, session_key);
  absl::StatusOr<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat("session key ", session_key, " does not exist"));
  SessionRecord record;
  record.warehouse = statement->ColumnText(0);
  record.session_id = statement->ColumnText(1);
  record.name = SessionName{record.warehouse, record.session_id}.Format();
  record.zone = statement->ColumnText(2);
  record.state = static_cast<SessionState>(statement->ColumnInt(3));
  record.start_time = absl::FromUnixNanos(statement->ColumnInt(4));
  if (!statement->ColumnIsNull(5)) record.end_time = absl::FromUnixNanos(statement->ColumnInt(5));
  record.counted_items = static_cast<uint64_t>(std::max<int64_t>(0, statement->ColumnInt(6)));
  record.uncertain_areas = static_cast<uint64_t>(std::max<int64_t>(0, statement->ColumnInt(7)));
  record.next_item_id = statement->ColumnInt(8);
  record.next_area_id = statement->ColumnInt(9);
  absl::StatusOr<Statement> vehicles =
      connection.Prepare("SELECT vehicle_id FROM session_vehicles WHERE session_key = ? ORDER BY vehicle_id");
  if (!vehicles.ok()) return vehicles.status();
  vehicles->Bind(1, session_key);
  while (true) {
    absl::StatusOr<bool> vehicle_row = vehicles->Step();
    if (!vehicle_row.ok()) return vehicle_row.status();
    if (!*vehicle_row) break;
    record.vehicle_ids.push_back(vehicles->ColumnText(0));
  }
  return record;
}

absl::Status InventoryStore::ValidateStartSession(absl::string_view parent, absl::string_view zone,
                                                  const std::vector<std::string>& vehicle_ids,
                                                  absl::string_view session_id) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  if (!zone.empty() && !IsValidLocationCode(zone)) {
    return absl::InvalidArgumentError(absl::StrCat("zone '", zone, "' must be 1..64 characters [A-Za-z0-9_.-]"));
  }
  if (!session_id.empty() && !IsValidResourceId(session_id)) {
    return absl::InvalidArgumentError(
        absl::StrCat("session id '", session_id, "' must be 1..63 characters [A-Za-z0-9_-]"));
  }
  if (vehicle_ids.size() > kMaxVehiclesPerSession) {
    return absl::InvalidArgumentError(absl::StrCat("at most ", kMaxVehiclesPerSession, " vehicles per session"));
  }
  for (const std::string& vehicle : vehicle_ids) {
    absl::Status status = CheckVehicleId(vehicle, "StartSession", /*allow_empty=*/false);
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

absl::StatusOr<SessionRecord> InventoryStore::StartSession(absl::string_view parent, absl::string_view zone,
                                                           const std::vector<std::string>& vehicle_ids,
                                                           absl::string_view session_id, absl::Time now) {
  if (absl::Status valid = ValidateStartSession(parent, zone, vehicle_ids, session_id); !valid.ok()) return valid;
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  std::lock_guard<std::mutex> lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  absl::Status status = transaction.Begin();
  if (!status.ok()) return status;
  absl::StatusOr<Statement> open = writer_->Prepare(
      "SELECT session_id FROM sessions WHERE warehouse = ? AND zone = ? AND state = 1 LIMIT 1");
  if (!open.ok()) return open.status();
  open->Bind(1, absl::string_view(*warehouse)).Bind(2, zone);
  absl::StatusOr<bool> open_row = open->Step();
  if (!open_row.ok()) return open_row.status();
  if (*open_row) {
    return absl::FailedPreconditionError(absl::StrCat(
        "warehouse '", *warehouse, "' already has an open session for zone '", zone, "': ",
        SessionName{*warehouse, open->ColumnText(0)}.Format(), "; end it first or keep using it"));
  }
  std::string id(session_id);
  absl::StatusOr<Statement> exists = writer_->Prepare("SELECT 1 FROM sessions WHERE warehouse = ? AND session_id = ?");
  if (!exists.ok()) return exists.status();
  if (id.empty()) {
    absl::StatusOr<int64_t> max_key = writer_->QueryInt("SELECT COALESCE(MAX(session_key), 0) FROM sessions");
    if (!max_key.ok()) return max_key.status();
    for (int64_t n = *max_key + 1;; ++n) {
      id = absl::StrCat("s", n);
      exists->Bind(1, absl::string_view(*warehouse)).Bind(2, absl::string_view(id));
      absl::StatusOr<bool> taken = exists->Step();
      if (!taken.ok()) return taken.status();
      exists->Reset();
      if (!*taken) break;
    }
  } else {
    exists->Bind(1, absl::string_view(*warehouse)).Bind(2, absl::string_view(id));
    absl::StatusOr<bool> taken = exists->Step();
    if (!taken.ok()) return taken.status();
    if (*taken) {
      return absl::AlreadyExistsError(
          absl::StrCat("session '", SessionName{*warehouse, id}.Format(), "' already exists"));
    }
  }
  absl::StatusOr<Statement> insert = writer_->Prepare(
      "INSERT INTO sessions (warehouse, session_id, zone, state, start_ns) VALUES (?, ?, ?, 1, ?)");
  if (!insert.ok()) return insert.status();
  insert->Bind(1, absl::string_view(*warehouse)).Bind(2, absl::string_view(id)).Bind(3, zone).Bind(4, absl::ToUnixNanos(now));
  status = insert->Run();
  if (!status.ok()) return status;
  const int64_t session_key = writer_->LastInsertRowId();
  absl::StatusOr<Statement> vehicle =
      writer_->Prepare("INSERT OR IGNORE INTO session_vehicles (session_key, vehicle_id) VALUES (?, ?)");
  if (!vehicle.ok()) return vehicle.status();
  for (const std::string& vehicle_id : vehicle_ids) {
    vehicle->Bind(1, session_key).Bind(2, absl::string_view(vehicle_id));
    status = vehicle->Run();
    if (!status.ok()) return status;
  }
  absl::StatusOr<SessionRecord> record = ReadSession(*writer_, session_key);
  if (!record.ok()) return record.status();
  status = transaction.Commit();
  if (!status.ok()) return status;
  return record;
}

absl::StatusOr<SessionRecord> InventoryStore::GetSession(absl::string_view name) {
  ReaderLease reader = AcquireReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), name);
  if (!key.ok()) return key.status();
  return ReadSession(reader.connection(), key->key);
}

absl::StatusOr<Page<SessionRecord>> InventoryStore::ListSessions(absl::string_view parent, int32_t page_size,
                                                                 absl::string_view page_token) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  absl::StatusOr<int32_t> size = ResolvePageSize(page_size, kDefaultSessionPageSize);
  if (!size.ok()) return size.status();
  absl::StatusOr<PagePosition> position = DecodePageToken(page_token, "sessions", parent);
  if (!position.ok()) return position.status();
  ReaderLease reader = AcquireReader();
  std::vector<int64_t> keys;
  {
    absl::StatusOr<Statement> statement = reader.connection().Prepare(
        "SELECT session_key FROM sessions WHERE warehouse = ? AND session_key > ? ORDER BY session_key LIMIT ?");
    if (!statement.ok()) return statement.status();
    statement->Bind(1, absl::string_view(*warehouse))
        .Bind(2, position->has_position ? position->last_key : std::numeric_limits<int64_t>::min())
        .Bind(3, static_cast<int64_t>(*size) + 1);
    while (true) {
      absl::StatusOr<bool> row = statement->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      keys.push_back(statement->ColumnInt(0));
    }
  }
  Page<SessionRecord> page;
  const bool more = keys.size() > static_cast<size_t>(*size);
  if (more) keys.resize(*size);
  for (int64_t key : keys) {
    absl::StatusOr<SessionRecord> record = ReadSession(reader.connection(), key);
    if (!record.ok()) return record.status();
    page.entries.push_back(std::move(*record));
  }
  if (more) page.next_page_token = EncodePageToken("sessions", parent, keys.back());
  return page;
}

absl::StatusOr<std::vector<SessionRecord>> InventoryStore::ListOpenSessions() {
  ReaderLease reader = AcquireReader();
  std::vector<int64_t> keys;
  {
    absl::StatusOr<Statement> statement =
        reader.connection().Prepare("SELECT session_key FROM sessions WHERE state = 1 ORDER BY session_key");
    if (!statement.ok()) return statement.status();
    while (true) {
      absl::StatusOr<bool> row = statement->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      keys.push_back(statement->ColumnInt(0));
    }
  }
  std::vector<SessionRecord> sessions;
  for (int64_t key : keys) {
    absl::StatusOr<SessionRecord> record = ReadSession(reader.connection(), key);
    if (!record.ok()) return record.status();
    sessions.push_back(std::move(*record));
  }
  return sessions;
}

absl::StatusOr<SessionRecord> InventoryStore::EndSession(absl::string_view name, absl::Time now) {
  std::lock_guard<std::mutex> lock(write_mutex_);
  absl::StatusOr<SessionKey> key = LookUpSession(*writer_, name);
  if (!key.ok()) return key.status();
  if (key->state == SessionState::kEnded) {
    return absl::FailedPreconditionError(absl::StrCat("session '", name, "' has already ended"));
  }
  absl::StatusOr<Statement> update =
      writer_->Prepare("UPDATE sessions SET state = 2, end_ns = ? WHERE session_key = ? AND state = 1");
  if (!update.ok()) return update.status();
  update->Bind(1, absl::ToUnixNanos(now)).Bind(2, key->key);
  absl::Status status = update->Run();
  if (!status.ok()) return status;
  return ReadSession(*writer_, key->key);
}

absl::Status InventoryStore::DeleteSession(absl::string_view name) {
  std::lock_guard<std::mutex> lock(write_mutex_);
  absl::StatusOr<SessionKey> key = LookUpSession(*writer_, name);
  if (!key.ok()) return key.status();
  if (key->state != SessionState::kEnded) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", name, "' is open; end it before deleting it"));
  }
  WriteTransaction transaction(*writer_);
  absl::Status status = transaction.Begin();
  if (!status.ok()) return status;
  // Every other table's rows of the session go with it (ON DELETE CASCADE; the writer enables foreign keys).
  absl::StatusOr<Statement> remove = writer_->Prepare("DELETE FROM sessions WHERE session_key = ?");
  if (!remove.ok()) return remove.status();
  remove->Bind(1, key->key);
  status = remove->Run();
  if (!status.ok()) return status;
  return transaction.Commit();
}

absl::Status InventoryStore::AddSessionVehicles(absl::string_view name, const std::vector<std::string>& vehicle_ids) {
  for (const std::string& vehicle : vehicle_ids) {
    absl::Status status = CheckVehicleId(vehicle, "AddSessionVehicles", /*allow_empty=*/false);
    if (!status.ok()) return status;
  }
  std::lock_guard<std::mutex> lock(write_mutex_);
  absl::StatusOr<SessionKey> key = LookUpSession(*writer_, name);
  if (!key.ok()) return key.status();
  if (key->state != SessionState::kOpen) {
    return absl::FailedPreconditionError(absl::StrCat("session '", name, "' has ended; vehicles cannot join it"));
  }
  WriteTransaction transaction(*writer_);
  absl::Status status = transaction.Begin();
  if (!status.ok()) return status;
  for (const std::string& vehicle_id : vehicle_ids) {
    absl::StatusOr<Statement> insert =
        writer_->Prepare("INSERT OR IGNORE INTO session_vehicles (session_key, vehicle_id) VALUES (?, ?)");
    if (!insert.ok()) return insert.status();
    insert->Bind(1, key->key).Bind(2, absl::string_view(vehicle_id));
    status = insert->Run();
    if (!status.ok()) return status;
  }
  return transaction.Commit();
}

// ---- Writes ----

absl::StatusOr<std::shared_ptr<const LocationIndex>> InventoryStore::LayoutIndexLocked(const std::string& warehouse) {
  auto it = layout_cache_.find(warehouse);
  if (it != layout_cache_.end()) return it->second;
  std::vector<LayoutLocation> locations;
  absl::StatusOr<Statement> statement = writer_->Prepare(
      "SELECT location_code, rack, zone, cx, cy, cz, length, width, height, yaw FROM locations WHERE warehouse = ?");
  if (!statement.ok()) return statement.status();
  statement->Bind(1, absl::string_view(warehouse));
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    LayoutLocation location;
    location.location_code = statement->ColumnText(0);
    location.rack = statement->ColumnText(1);
    location.zone = statement->ColumnText(2);
    location.cuboid = ReadCuboid(*statement, 3);
    locations.push_back(std::move(location));
  }
  auto index = std::make_shared<const LocationIndex>(std::move(locations));
  layout_cache_[warehouse] = index;
  return std::shared_ptr<const LocationIndex>(index);
}

absl::Status InventoryStore::ApplyFrameBatch(absl::string_view session, const FrameBatch& batch) {
  absl::Status status = ValidateBatch(batch);
  if (!status.ok()) return status;
  std::lock_guard<std::mutex> lock(write_mutex_);
  absl::StatusOr<SessionKey> key = LookUpSession(*writer_, session);
  if (!key.ok()) return key.status();
  if (key->state != SessionState::kOpen) {
    return absl::FailedPreconditionError(absl::StrCat("session '", session, "' has ended; it takes no more frames"));
  }
  WriteTransaction transaction(*writer_);
  status = transaction.Begin();
  if (!status.ok()) return status;
  status = ApplyBatchLocked(*key, batch);
  if (!status.ok()) return status;
  return transaction.Commit();
}

absl::Status InventoryStore::ApplyBatchLocked(const SessionKey& session, const FrameBatch& batch) {
  absl::StatusOr<std::shared_ptr<const LocationIndex>> index = LayoutIndexLocked(session.name.warehouse);
  if (!index.ok()) return index.status();
  absl::Status status;
  if (!batch.upsert_items.empty()) {
    absl::StatusOr<Statement> upsert = writer_->Prepare(absl::StrCat(
        "INSERT INTO items (session_key, ", kItemColumns,
        ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (session_key, object_id) DO UPDATE "
        "SET cx = excluded.cx, cy = excluded.cy, cz = excluded.cz, length = excluded.length, width = excluded.width, "
        "height = excluded.height, yaw = excluded.yaw, confidence = excluded.confidence, observations = "
        "excluded.observations, first_seen_ns = MIN(first_seen_ns, excluded.first_seen_ns), last_seen_ns = "
        "MAX(last_seen_ns, excluded.last_seen_ns), vehicle_id = excluded.vehicle_id, location_code = "
        "excluded.location_code, rack = excluded.rack, zone = excluded.zone"));
    if (!upsert.ok()) return upsert.status();
    for (const ItemRecord& item : batch.upsert_items) {
      const LayoutLocation* location = (*index)->Find(item.cuboid.center_m);
      upsert->Bind(1, session.key).Bind(2, item.object_id);
      BindCuboid(*upsert, 3, item.cuboid);
      upsert->Bind(10, item.confidence)
          .Bind(11, static_cast<int64_t>(item.observations))
          .Bind(12, absl::ToUnixNanos(item.first_seen))
          .Bind(13, absl::ToUnixNanos(item.last_seen))
          .Bind(14, absl::string_view(item.vehicle_id))
          .Bind(15, location ? absl::string_view(location->location_code) : absl::string_view())
          .Bind(16, location ? absl::string_view(location->rack) : absl::string_view())
          .Bind(17, location ? absl::string_view(location->zone) : absl::string_view());
      status = upsert->Run();
      if (!status.ok()) return status;
    }
  }
  if (!batch.delete_item_ids.empty()) {
    absl::StatusOr<Statement> remove = writer_->Prepare("DELETE FROM items WHERE session_key = ? AND object_id = ?");
    if (!remove.ok()) return remove.status();
    for (int64_t id : batch.delete_item_ids) {
      remove->Bind(1, session.key).Bind(2, id);
      status = remove->Run();
      if (!status.ok()) return status;
    }
  }
  if (!batch.upsert_uncertain_areas.empty()) {
    absl::StatusOr<Statement> upsert = writer_->Prepare(absl::StrCat(
        "INSERT INTO uncertain_areas (session_key, ", kAreaColumns,
        ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (session_key, area_id) DO UPDATE SET cx = "
        "excluded.cx, cy = excluded.cy, cz = excluded.cz, length = excluded.length, width = excluded.width, height = "
        "excluded.height, yaw = excluded.yaw, kind = excluded.kind, confidence = excluded.confidence, vehicle_id = "
        "excluded.vehicle_id, last_seen_ns = excluded.last_seen_ns"));
    if (!upsert.ok()) return upsert.status();
    for (const UncertainAreaRecord& area : batch.upsert_uncertain_areas) {
      upsert->Bind(1, session.key).Bind(2, area.area_id);
      BindCuboid(*upsert, 3, area.cuboid);
      upsert->Bind(10, static_cast<int64_t>(area.kind))
          .Bind(11, area.confidence)
          .Bind(12, absl::string_view(area.vehicle_id))
          .Bind(13, absl::ToUnixNanos(area.last_seen));
      status = upsert->Run();
      if (!status.ok()) return status;
    }
  }
  if (!batch.delete_uncertain_area_ids.empty()) {
    absl::StatusOr<Statement> remove =
        writer_->Prepare("DELETE FROM uncertain_areas WHERE session_key = ? AND area_id = ?");
    if (!remove.ok()) return remove.status();
    for (int64_t id : batch.delete_uncertain_area_ids) {
      remove->Bind(1, session.key).Bind(2, id);
      status = remove->Run();
      if (!status.ok()) return status;
    }
  }
  const auto identity = [](int64_t id) { return id; };
  const int64_t next_item_id = NextIdAfter(
      batch.upsert_items, [](const ItemRecord& item) { return item.object_id; },
      NextIdAfter(batch.delete_item_ids, identity, 1));
  const int64_t next_area_id = NextIdAfter(
      batch.upsert_uncertain_areas, [](const UncertainAreaRecord& area) { return area.area_id; },
      NextIdAfter(batch.delete_uncertain_area_ids, identity, 1));
  if (next_item_id > 1 || next_area_id > 1) {
    absl::StatusOr<Statement> advance = writer_->Prepare(
        "UPDATE sessions SET next_item_id = MAX(next_item_id, ?), next_area_id = MAX(next_area_id, ?) "
        "WHERE session_key = ?");
    if (!advance.ok()) return advance.status();
    advance->Bind(1, next_item_id).Bind(2, next_area_id).Bind(3, session.key);
    status = advance->Run();
    if (!status.ok()) return status;
  }
  if (!batch.object_points.empty()) {
    absl::StatusOr<Statement> exists = writer_->Prepare("SELECT 1 FROM items WHERE session_key = ? AND object_id = ?");
    if (!exists.ok()) return exists.status();
    absl::StatusOr<Statement> upsert = writer_->Prepare(
        "INSERT INTO object_points (session_key, object_id, voxel_size_m, point_count, points) VALUES (?, ?, ?, ?, ?) "
        "ON CONFLICT (session_key, object_id) DO UPDATE SET voxel_size_m = excluded.voxel_size_m, point_count = "
        "excluded.point_count, points = excluded.points");
    if (!upsert.ok()) return upsert.status();
    std::vector<float> packed;
    for (const ObjectPoints& points : batch.object_points) {
      exists->Bind(1, session.key).Bind(2, points.object_id);
      absl::StatusOr<bool> found = exists->Step();
      if (!found.ok()) return found.status();
      exists->Reset();
      if (!*found) {
        return absl::InvalidArgumentError(absl::StrCat("points for object ", points.object_id,
                                                       ": the object is not an item of session ", session.name.Format()));
      }
      packed.resize(points.points_m.size() * kFloatsPerPoint);
      for (size_t i = 0; i < points.points_m.size(); ++i) {
        std::memcpy(&packed[i * kFloatsPerPoint], points.points_m[i].data(), sizeof(float) * kFloatsPerPoint);
      }
      upsert->Bind(1, session.key)
          .Bind(2, points.object_id)
          .Bind(3, points.voxel_size_m)
          .Bind(4, static_cast<int64_t>(points.points_m.size()))
          .BindBlob(5, packed.data(), static_cast<int64_t>(packed.size() * sizeof(float)));
      status = upsert->Run();
      if (!status.ok()) return status;
    }
  }
  if (!batch.poses.empty()) {
    absl::StatusOr<Statement> insert = writer_->Prepare(
        "INSERT OR REPLACE INTO pose_samples (session_key, vehicle_id, stamp_ns, x, y, yaw) VALUES (?, ?, ?, ?, ?, ?)");
    if (!insert.ok()) return insert.status();
    for (const PoseSample& pose : batch.poses) {
      insert->Bind(1, session.key)
          .Bind(2, absl::string_view(pose.vehicle_id))
          .Bind(3, absl::ToUnixNanos(pose.stamp))
          .Bind(4, pose.pose.x_m)
          .Bind(5, pose.pose.y_m)
          .Bind(6, pose.pose.yaw_rad);
      status = insert->Run();
      if (!status.ok()) return status;
    }
  }
  return absl::OkStatus();
}

// ---- Layout ----

absl::StatusOr<size_t> InventoryStore::ImportLayoutJson(absl::string_view parent, absl::string_view json_text) {
  absl::StatusOr<WarehouseLayout> layout = ParseLayoutJson(json_text);
  if (!layout.ok()) return layout.status();
  return ImportLayout(parent, *layout);
}

absl::StatusOr<size_t> InventoryStore::ImportLayoutCsv(absl::string_view parent, absl::string_view csv_text) {
  absl::StatusOr<WarehouseLayout> layout = ParseLayoutCsv(csv_text);
  if (!layout.ok()) return layout.status();
  return ImportLayout(parent, *layout);
}

absl::StatusOr<size_t> InventoryStore::ImportLayout(absl::string_view parent, const WarehouseLayout& layout) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  if (!layout.warehouse.empty() && layout.warehouse != *warehouse) {
    return absl::InvalidArgumentError(absl::StrCat("the layout is for warehouse '", layout.warehouse,
                                                   "', not for '", *warehouse, "'"));
  }
  if (layout.locations.empty()) return absl::InvalidArgumentError("the layout has no locations");
  std::set<std::string> codes;
  std::map<std::string, const LayoutLocation*> first_of_rack;  // counts are kept per rack, so one zone each
  for (const LayoutLocation& location : layout.locations) {
    if (!IsValidLocationCode(location.location_code) || !IsValidLocationCode(location.rack) ||
        !IsValidLocationCode(location.zone)) {
      return absl::InvalidArgumentError(absl::StrCat("location '", location.location_code,
                                                     "': code, rack and zone must be 1..64 characters [A-Za-z0-9_.-]"));
    }
    absl::Status status = CheckCuboidRecord(location.cuboid, location.location_code);
    if (!status.ok()) return status;
    if (location.cuboid.size_m.maxCoeff() > kMaxLocationSideM) {
      return absl::InvalidArgumentError(absl::StrCat("location '", location.location_code, "' is ",
                                                     location.cuboid.size_m.maxCoeff(), " m long, more than the ",
                                                     kMaxLocationSideM, " m a storage location may span"));
    }
    if (!codes.insert(location.location_code).second) {
      return absl::InvalidArgumentError(absl::StrCat("location '", location.location_code, "' appears twice"));
    }
    auto [rack, added] = first_of_rack.emplace(location.rack, &location);
    if (!added && rack->second->zone != location.zone) {
      return absl::InvalidArgumentError(absl::StrCat(
          "rack '", location.rack, "' is in zone '", rack->second->zone, "' at location '",
          rack->second->location_code, "' and in zone '", location.zone, "' at location '", location.location_code,
          "'; a rack belongs to one zone"));
    }
  }
  std::lock_guard<std::mutex> lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  absl::Status status = transaction.Begin();
  if (!status.ok()) return status;
  for (const char* table : {"locations", "racks"}) {
    absl::StatusOr<Statement> clear = writer_->Prepare(absl::StrCat("DELETE FROM ", table, " WHERE warehouse = ?"));
    if (!clear.ok()) return clear.status();
    clear->Bind(1, absl::string_view(*warehouse));
    status = clear->Run();
    if (!status.ok()) return status;
  }
  absl::StatusOr<Statement> insert = writer_->Prepare(
      "INSERT INTO locations (warehouse, location_code, rack, zone, cx, cy, cz, length, width, height, yaw) VALUES "
      "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!insert.ok()) return insert.status();
  for (const LayoutLocation& location : layout.locations) {
    insert->Bind(1, absl::string_view(*warehouse))
        .Bind(2, absl::string_view(location.location_code))
        .Bind(3, absl::string_view(location.rack))
        .Bind(4, absl::string_view(location.zone));
    BindCuboid(*insert, 5, location.cuboid);
    status = insert->Run();
    if (!status.ok()) return status;
  }
  absl::StatusOr<Statement> insert_rack = writer_->Prepare(
      "INSERT OR REPLACE INTO racks (warehouse, rack, zone, cx, cy, cz, length, width, height, yaw) VALUES "
      "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!insert_rack.ok()) return insert_rack.status();
  for (const LayoutRack& rack : layout.racks) {
    insert_rack->Bind(1, absl::string_view(*warehouse))
        .Bind(2, absl::string_view(rack.rack))
        .Bind(3, absl::string_view(rack.zone));
    BindCuboid(*insert_rack, 4, rack.footprint);
    status = insert_rack->Run();
    if (!status.ok()) return status;
  }
  layout_cache_.erase(*warehouse);
  status = ReassignLocationsLocked(*warehouse);
  if (!status.ok()) {
    layout_cache_.erase(*warehouse);
    return status;
  }
  status = transaction.Commit();
  // The cached index was built inside the transaction; drop it if the commit failed.
  if (!status.ok()) {
    layout_cache_.erase(*warehouse);
    return status;
  }
  return layout.locations.size();
}

absl::Status InventoryStore::ReassignLocationsLocked(const std::string& warehouse) {
  absl::StatusOr<std::shared_ptr<const LocationIndex>> index = LayoutIndexLocked(warehouse);
  if (!index.ok()) return index.status();
  struct Move {
    int64_t session_key;
    int64_t object_id;
    const LayoutLocation* location;
  };
  std::vector<Move> moves;
  {
    absl::StatusOr<Statement> select = writer_->Prepare(
        "SELECT i.session_key, i.object_id, i.cx, i.cy, i.cz, i.location_code, i.rack, i.zone FROM items i JOIN "
        "sessions s ON "
        "s.session_key = i.session_key WHERE s.warehouse = ? AND s.state = 1");
    if (!select.ok()) return select.status();
    select->Bind(1, absl::string_view(warehouse));
    while (true) {
      absl::StatusOr<bool> row = select->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      const LayoutLocation* location =
          (*index)->Find(Eigen::Vector3d(select->ColumnDouble(2), select->ColumnDouble(3), select->ColumnDouble(4)));
      // A location can keep its code and move to another rack or zone.
      const bool same = location ? location->location_code == select->ColumnText(5) &&
                                       location->rack == select->ColumnText(6) && location->zone == select->ColumnText(7)
                                 : select->ColumnText(5).empty();
      if (!same) {
        moves.push_back({select->ColumnInt(0), select->ColumnInt(1), location});
      }
    }
  }
  absl::StatusOr<Statement> update = writer_->Prepare(
      "UPDATE items SET location_code = ?, rack = ?, zone = ? WHERE session_key = ? AND object_id = ?");
  if (!update.ok()) return update.status();
  for (const Move& move : moves) {
    update->Bind(1, move.location ? absl::string_view(move.location->location_code) : absl::string_view())
        .Bind(2, move.location ? absl::string_view(move.location->rack) : absl::string_view())
        .Bind(3, move.location ? absl::string_view(move.location->zone) : absl::string_view())
        .Bind(4, move.session_key)
        .Bind(5, move.object_id);
    absl::Status status = update->Run();
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

absl::StatusOr<WarehouseLayout> InventoryStore::GetLayout(absl::string_view parent) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  ReaderLease reader = AcquireReader();
  WarehouseLayout layout;
  layout.warehouse = *warehouse;
  absl::StatusOr<Statement> locations = reader.connection().Prepare(
      "SELECT location_code, rack, zone, cx, cy, cz, length, width, height, yaw FROM locations WHERE warehouse = ? "
      "ORDER BY location_code");
  if (!locations.ok()) return locations.status();
  locations->Bind(1, absl::string_view(*warehouse));
  while (true) {
    absl::StatusOr<bool> row = locations->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    layout.locations.push_back(
        {locations->ColumnText(0), locations->ColumnText(1), locations->ColumnText(2), ReadCuboid(*locations, 3)});
  }
  absl::StatusOr<Statement> racks = reader.connection().Prepare(
      "SELECT rack, zone, cx, cy, cz, length, width, height, yaw FROM racks WHERE warehouse = ? ORDER BY rack");
  if (!racks.ok()) return racks.status();
  racks->Bind(1, absl::string_view(*warehouse));
  while (true) {
    absl::StatusOr<bool> row = racks->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    layout.racks.push_back({racks->ColumnText(0), racks->ColumnText(1), ReadCuboid(*racks, 2)});
  }
  return layout;
}

absl::StatusOr<std::string> InventoryStore::AssignLocationCode(absl::string_view parent, const Eigen::Vector3d& point_m) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  if (!point_m.allFinite()) return absl::InvalidArgumentError("the point must be finite");
  std::shared_ptr<const LocationIndex> index;
  {
    std::lock_guard<std::mutex> lock(write_mutex_);
    absl::StatusOr<std::shared_ptr<const LocationIndex>> cached = LayoutIndexLocked(*warehouse);
    if (!cached.ok()) return cached.status();
    index = *cached;
  }
  const LayoutLocation* location = index->Find(point_m);
  return location ? location->location_code : std::string();
}

absl::StatusOr<size_t> InventoryStore::ImportExpectedCountsCsv(absl::string_view parent, absl::string_view csv_text) {
  absl::StatusOr<std::string> warehouse = ParseWarehouseName(parent);
  if (!warehouse.ok()) return warehouse.status();
  absl::StatusOr<std::unordered_map<std::string, uint64_t>> counts = ParseExpectedCountsCsv(csv_text);
  if (!counts.ok()) return counts.status();
  std::lock_guard<std::mutex> lock(write_mutex_);
  WriteTransaction transaction(*writer_);
  absl::Status status = transaction.Begin();
  if (!status.ok()) return status;
  absl::StatusOr<Statement> clear = writer_->Prepare("DELETE FROM expected_counts WHERE warehouse = ?");
  if (!clear.ok()) return clear.status();
  clear->Bind(1, absl::string_view(*warehouse));
  status = clear->Run();
  if (!status.ok()) return status;
  absl::StatusOr<Statement> insert =
      writer_->Prepare("INSERT INTO expected_counts (warehouse, location_code, expected) VALUES (?, ?, ?)");
  if (!insert.ok()) return insert.status();
  for (const auto& [code, expected] : *counts) {
    insert->Bind(1, absl::string_view(*warehouse)).Bind(2, absl::string_view(code)).Bind(3, static_cast<int64_t>(expected));
    status = insert->Run();
    if (!status.ok()) return status;
  }
  status = transaction.Commit();
  if (!status.ok()) return status;
  return counts->size();
}

// ---- Queries ----

absl::StatusOr<CountResult> InventoryStore::CountItems(absl::string_view session, GroupBy group_by,
                                                       absl::string_view filter_text) {
  if (group_by == GroupBy::kUnspecified) group_by = GroupBy::kNone;
  if (group_by != GroupBy::kNone && group_by != GroupBy::kZone && group_by != GroupBy::kRack &&
      group_by != GroupBy::kLocation) {
    return absl::InvalidArgumentError("group_by must be none, zone, rack or location");
  }
  absl::StatusOr<ItemFilter> filter = ParseItemFilter(filter_text);
  if (!filter.ok()) return filter.status();
  ReaderLease reader = AcquireReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();

  const char* group_column = group_by == GroupBy::kZone       ? "zone"
                             : group_by == GroupBy::kRack     ? "rack"
                             : group_by == GroupBy::kLocation ? "location_code"
                                                              : nullptr;
  if (filter->min_confidence && group_by != GroupBy::kLocation && !filter->location) {
    return CountByConfidenceBand(reader.connection(), key->key, group_column, *filter);
  }

  // The coarsest maintained table that has every column the grouping and the filter need.
  const char* table = nullptr;
  const char* table_key = nullptr;  // the column that identifies a row of a count table
  std::string where = " WHERE session_key = ?";
  if (filter->min_confidence) {
    table = "items";
  } else if (group_by == GroupBy::kLocation || filter->location) {
    table = "location_counts";
    table_key = "location_code";
  } else if (group_by == GroupBy::kRack || filter->rack) {
    table = "rack_counts";
    table_key = "rack";
  } else if (group_by == GroupBy::kZone || filter->zone) {
    table = "zone_counts";
    table_key = "zone";
  }
  CountResult result;
  if (table == nullptr) {
    absl::StatusOr<SessionRecord> record = ReadSession(reader.connection(), key->key);
    if (!record.ok()) return record.status();
    result.total = record->counted_items;
    result.counts.push_back({"", result.total});
    return result;
  }
  if (table_key != nullptr) where += " AND n > 0";
  std::vector<Binding> binds = {key->key};
  AppendFilterConditions(*filter, &where, &binds);
  const char* count_expression = table_key == nullptr ? "COUNT(*)" : "SUM(n)";
  // No ORDER BY (results are sorted here), and "+column" in GROUP BY: either would make the planner walk the
  // primary key in order instead of using the filter's index.
  std::string sql;
  if (group_column == nullptr) {
    sql = absl::StrCat("SELECT '', ", count_expression, " FROM ", table, where);
  } else if (table_key != nullptr && std::string_view(group_column) == table_key) {
    sql = absl::StrCat("SELECT ", group_column, ", n FROM ", table, where);
  } else {
    sql = absl::StrCat("SELECT ", group_column, ", ", count_expression, " FROM ", table, where, " GROUP BY +",
                       group_column);
  }
  absl::StatusOr<Statement> statement = reader.connection().Prepare(sql);
  if (!statement.ok()) return statement.status();
  BindAll(*statement, binds);
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    const int64_t count = statement->ColumnInt(1);
    if (group_column != nullptr && count <= 0) continue;
    result.counts.push_back({statement->ColumnText(0), static_cast<uint64_t>(std::max<int64_t>(0, count))});
    result.total += result.counts.back().count;
  }
  if (group_column == nullptr && result.counts.empty()) result.counts.push_back({"", 0});
  std::sort(result.counts.begin(), result.counts.end(),
            [](const ItemCount& a, const ItemCount& b) { return a.key < b.key; });
  return result;
}

absl::StatusOr<Page<ItemRecord>> InventoryStore::ListItems(absl::string_view session, absl::string_view filter_text,
                                                           int32_t page_size, absl::string_view page_token) {
  absl::StatusOr<ItemFilter> filter = ParseItemFilter(filter_text);
  if (!filter.ok()) return filter.status();
  absl::StatusOr<int32_t> size = ResolvePageSize(page_size, kDefaultItemPageSize);
  if (!size.ok()) return size.status();
  const std::string scope = absl::StrCat(session, "\n", filter_text);
  absl::StatusOr<PagePosition> position = DecodePageToken(page_token, "items", scope);
  if (!position.ok()) return position.status();
  ReaderLease reader = AcquireReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  std::string where = " WHERE session_key = ? AND object_id > ?";
  std::vector<Binding> binds = {key->key,
                                position->has_position ? position->last_key : std::numeric_limits<int64_t>::min()};
  AppendFilterConditions(*filter, &where, &binds);
  binds.push_back(static_cast<int64_t>(*size) + 1);
  absl::StatusOr<Statement> statement = reader.connection().Prepare(
      absl::StrCat("SELECT ", kItemColumns, " FROM items", where, " ORDER BY object_id LIMIT ?"));
  if (!statement.ok()) return statement.status();
  BindAll(*statement, binds);
  Page<ItemRecord> page;
  const std::string session_name = key->name.Format();
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    page.entries.push_back(ReadItem(*statement, session_name));
  }
  if (page.entries.size() > static_cast<size_t>(*size)) {
    page.entries.resize(*size);
    page.next_page_token = EncodePageToken("items", scope, page.entries.back().object_id);
  }
  return page;
}

absl::StatusOr<Page<UncertainAreaRecord>> InventoryStore::ListUncertainAreas(absl::string_view session,
                                                                             int32_t page_size,
                                                                             absl::string_view page_token) {
  absl::StatusOr<int32_t> size = ResolvePageSize(page_size, kDefaultItemPageSize);
  if (!size.ok()) return size.status();
  absl::StatusOr<PagePosition> position = DecodePageToken(page_token, "uncertain_areas", session);
  if (!position.ok()) return position.status();
  ReaderLease reader = AcquireReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  absl::StatusOr<Statement> statement = reader.connection().Prepare(absl::StrCat(
      "SELECT ", kAreaColumns, " FROM uncertain_areas WHERE session_key = ? AND area_id > ? ORDER BY area_id LIMIT ?"));
  if (!statement.ok()) return statement.status();
  statement->Bind(1, key->key)
      .Bind(2, position->has_position ? position->last_key : std::numeric_limits<int64_t>::min())
      .Bind(3, static_cast<int64_t>(*size) + 1);
  Page<UncertainAreaRecord> page;
  const std::string session_name = key->name.Format();
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    page.entries.push_back(ReadArea(*statement, session_name));
  }
  if (page.entries.size() > static_cast<size_t>(*size)) {
    page.entries.resize(*size);
    page.next_page_token = EncodePageToken("uncertain_areas", session, page.entries.back().area_id);
  }
  return page;
}

absl::StatusOr<std::vector<Discrepancy>> InventoryStore::GetDiscrepancies(absl::string_view session,
                                                                          absl::string_view expected_counts_csv) {
  std::unordered_map<std::string, uint64_t> expected;
  const bool from_request = !expected_counts_csv.empty();
  if (from_request) {
    absl::StatusOr<std::unordered_map<std::string, uint64_t>> parsed = ParseExpectedCountsCsv(expected_counts_csv);
    if (!parsed.ok()) return parsed.status();
    expected = std::move(*parsed);
  }
  ReaderLease reader = AcquireBulkReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  absl::StatusOr<SessionRecord> record = ReadSession(reader.connection(), key->key);
  if (!record.ok()) return record.status();
  if (!from_request) {
    absl::StatusOr<Statement> statement =
        reader.connection().Prepare("SELECT location_code, expected FROM expected_counts WHERE warehouse = ?");
    if (!statement.ok()) return statement.status();
    statement->Bind(1, absl::string_view(key->name.warehouse));
    while (true) {
      absl::StatusOr<bool> row = statement->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      expected[statement->ColumnText(0)] = static_cast<uint64_t>(statement->ColumnInt(1));
    }
    if (expected.empty()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "no expected counts for warehouse '", key->name.warehouse,
          "': import a WMS CSV (location_code,expected_count) first or pass one with the request"));
    }
  }
  // A zone session is compared only with the expected counts of its zone.
  std::unordered_map<std::string, std::string> zone_of_code;
  if (!record->zone.empty()) {
    absl::StatusOr<Statement> zones =
        reader.connection().Prepare("SELECT location_code, zone FROM locations WHERE warehouse = ?");
    if (!zones.ok()) return zones.status();
    zones->Bind(1, absl::string_view(key->name.warehouse));
    while (true) {
      absl::StatusOr<bool> row = zones->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      zone_of_code[zones->ColumnText(0)] = zones->ColumnText(1);
    }
  }
  auto in_session_zone = [&](const std::string& code) {
    if (record->zone.empty()) return true;
    auto it = zone_of_code.find(code);
    return (it != zone_of_code.end() ? it->second : ZoneFromCode(code)) == record->zone;
  };
  std::map<std::string, Discrepancy> by_code;
  for (const auto& [code, count] : expected) {
    if (in_session_zone(code)) by_code[code] = Discrepancy{code, count, 0};
  }
  absl::StatusOr<Statement> counted = reader.connection().Prepare(
      "SELECT location_code, n FROM location_counts WHERE session_key = ? AND n > 0 AND location_code != ''");
  if (!counted.ok()) return counted.status();
  counted->Bind(1, key->key);
  while (true) {
    absl::StatusOr<bool> row = counted->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    const std::string code = counted->ColumnText(0);
    if (!in_session_zone(code)) continue;  // no expectation was taken for it either
    Discrepancy& entry = by_code[code];
    entry.location_code = code;
    entry.counted = static_cast<uint64_t>(counted->ColumnInt(1));
  }
  std::vector<Discrepancy> discrepancies;
  for (auto& [code, entry] : by_code) {
    if (entry.expected != entry.counted) discrepancies.push_back(entry);
  }
  return discrepancies;
}

absl::StatusOr<std::string> InventoryStore::ExportSession(absl::string_view session, ExportFormat format) {
  if (format != ExportFormat::kCsv && format != ExportFormat::kJson) {
    return absl::InvalidArgumentError("the export format must be CSV or JSON");
  }
  ReaderLease reader = AcquireBulkReader();
  // One read transaction, so the session, items and areas are one consistent snapshot.
  ReadTransaction snapshot(reader.connection());
  absl::Status status = snapshot.Begin();
  if (!status.ok()) return status;
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  absl::StatusOr<SessionRecord> record = ReadSession(reader.connection(), key->key);
  if (!record.ok()) return record.status();
  std::vector<ItemRecord> items;
  std::vector<UncertainAreaRecord> areas;
  {
    absl::StatusOr<Statement> statement = reader.connection().Prepare(
        absl::StrCat("SELECT ", kItemColumns, " FROM items WHERE session_key = ? ORDER BY object_id"));
    if (!statement.ok()) return statement.status();
    statement->Bind(1, key->key);
    while (true) {
      absl::StatusOr<bool> row = statement->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      items.push_back(ReadItem(*statement, record->name));
    }
  }
  {
    absl::StatusOr<Statement> statement = reader.connection().Prepare(
        absl::StrCat("SELECT ", kAreaColumns, " FROM uncertain_areas WHERE session_key = ? ORDER BY area_id"));
    if (!statement.ok()) return statement.status();
    statement->Bind(1, key->key);
    while (true) {
      absl::StatusOr<bool> row = statement->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      areas.push_back(ReadArea(*statement, record->name));
    }
  }
  if (format == ExportFormat::kCsv) {
    std::string csv =
        "kind,id,location_code,rack,zone,x,y,z,length,width,height,yaw,confidence,observations,first_seen,last_seen,"
        "vehicle_id\n";
    for (const ItemRecord& item : items) {
      const Cuboid& c = item.cuboid;
      absl::StrAppendFormat(&csv, "item,%d,%s,%s,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.5f,%s,%d,%s,%s,%s\n",
                            item.object_id, item.location_code, item.rack, item.zone, c.center_m.x(), c.center_m.y(),
                            c.center_m.z(), c.size_m.x(), c.size_m.y(), c.size_m.z(), c.yaw_rad,
                            RoundTripDecimal(item.confidence),
                            item.observations, Rfc3339(item.first_seen), Rfc3339(item.last_seen),
                            item.vehicle_id);
    }
    for (const UncertainAreaRecord& area : areas) {
      const Cuboid& c = area.cuboid;
      absl::StrAppendFormat(&csv, "%s,%d,,,,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.5f,%s,,,%s,%s\n",
                            area.kind == UncertaintyKind::kDetection ? "uncertain_detection" : "uncertain_position",
                            area.area_id, c.center_m.x(), c.center_m.y(), c.center_m.z(), c.size_m.x(), c.size_m.y(),
                            c.size_m.z(), c.yaw_rad, RoundTripDecimal(area.confidence), Rfc3339(area.last_seen),
                            area.vehicle_id);
    }
    return csv;
  }
  nlohmann::json json;
  json["session"] = {{"name", record->name},
                     {"zone", record->zone},
                     {"state", record->state == SessionState::kOpen ? "OPEN" : "ENDED"},
                     {"start_time", Rfc3339(record->start_time)},
                     {"end_time", record->end_time ? Rfc3339(*record->end_time) : ""},
                     {"counted_items", record->counted_items},
                     {"uncertain_areas", record->uncertain_areas},
                     {"vehicle_ids", record->vehicle_ids}};
  json["items"] = nlohmann::json::array();
  for (const ItemRecord& item : items) {
    json["items"].push_back({{"name", item.name},
                             {"id", item.object_id},
                             {"cuboid", CuboidJson(item.cuboid)},
                             {"confidence", item.confidence},
                             {"observations", item.observations},
                             {"first_seen", Rfc3339(item.first_seen)},
                             {"last_seen", Rfc3339(item.last_seen)},
                             {"vehicle_id", item.vehicle_id},
                             {"location_code", item.location_code},
                             {"rack", item.rack},
                             {"zone", item.zone}});
  }
  json["uncertain_areas"] = nlohmann::json::array();
  for (const UncertainAreaRecord& area : areas) {
    json["uncertain_areas"].push_back(
        {{"name", area.name},
         {"id", area.area_id},
         {"kind", area.kind == UncertaintyKind::kDetection ? "DETECTION" : "POSITION"},
         {"cuboid", CuboidJson(area.cuboid)},
         {"confidence", area.confidence},
         {"last_seen", Rfc3339(area.last_seen)},
         {"vehicle_id", area.vehicle_id}});
  }
  return json.dump(2) + "\n";
}

absl::StatusOr<ObjectPoints> InventoryStore::GetObjectPoints(absl::string_view session, int64_t object_id) {
  ReaderLease reader = AcquireReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  absl::StatusOr<Statement> statement = reader.connection().Prepare(
      "SELECT voxel_size_m, point_count, points FROM object_points WHERE session_key = ? AND object_id = ?");
  if (!statement.ok()) return statement.status();
  statement->Bind(1, key->key).Bind(2, object_id);
  absl::StatusOr<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) {
    return absl::NotFoundError(absl::StrCat("item ", object_id, " of session '", session, "' has no stored points"));
  }
  ObjectPoints points;
  points.object_id = object_id;
  points.voxel_size_m = statement->ColumnDouble(0);
  const int64_t count = statement->ColumnInt(1);
  const std::string blob = statement->ColumnBlob(2);
  if (count < 0 || blob.size() != static_cast<size_t>(count) * kFloatsPerPoint * sizeof(float)) {
    return absl::DataLossError(absl::StrCat("the stored points of item ", object_id, " have ", blob.size(),
                                            " bytes for ", count, " points"));
  }
  points.points_m.resize(count);
  for (int64_t i = 0; i < count; ++i) {
    std::memcpy(points.points_m[i].data(), blob.data() + i * kFloatsPerPoint * sizeof(float),
                kFloatsPerPoint * sizeof(float));
  }
  return points;
}

absl::StatusOr<std::vector<PoseSample>> InventoryStore::GetTrajectories(absl::string_view session,
                                                                        absl::string_view vehicle_id) {
  ReaderLease reader = AcquireBulkReader();
  absl::StatusOr<SessionKey> key = LookUpSession(reader.connection(), session);
  if (!key.ok()) return key.status();
  absl::StatusOr<Statement> statement = reader.connection().Prepare(
      "SELECT vehicle_id, stamp_ns, x, y, yaw FROM pose_samples WHERE session_key = ? AND (? = '' OR vehicle_id = ?) "
      "ORDER BY vehicle_id, stamp_ns");
  if (!statement.ok()) return statement.status();
  statement->Bind(1, key->key).Bind(2, vehicle_id).Bind(3, vehicle_id);
  std::vector<PoseSample> samples;
  while (true) {
    absl::StatusOr<bool> row = statement->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    samples.push_back({statement->ColumnText(0), absl::FromUnixNanos(statement->ColumnInt(1)),
                       Pose2{statement->ColumnDouble(2), statement->ColumnDouble(3), statement->ColumnDouble(4)}});
  }
  return samples;
}

}  // namespace rackscan::inventory
