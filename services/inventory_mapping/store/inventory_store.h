#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_STORE_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_STORE_H_

// The persistent inventory map: count sessions, their counted items and uncertain areas, object point
// samples, vehicle trajectories, the warehouse layout and WMS expected counts, in one SQLite file.
//
// Durability: WAL journal with synchronous=NORMAL. Every write method is one transaction; a process killed
// at any point (SIGKILL) loses at most the transaction in flight, and reopening the file resumes open
// sessions as they were (ListOpenSessions). A power cut may additionally lose the last few commits (that is
// what synchronous=NORMAL trades for speed), never consistency.
//
// Threading: every method is thread-safe. Writes are serialised on one writer connection (one writer per
// process; another process writing the same file waits up to busy_timeout, then gets UNAVAILABLE). Reads
// use a pool of read-only connections and see the last committed state without waiting for writers.
//
// Errors: INVALID_ARGUMENT for malformed names, filters, page sizes/tokens and records; NOT_FOUND for an
// unknown session; FAILED_PRECONDITION for state conflicts (ending an ended session, writing to it) and for
// a database file that is not ours (foreign, corrupt or newer schema: refused, never modified).

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include "absl/strings/string_view.h"
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "services/inventory_mapping/store/inventory_types.h"
#include "services/inventory_mapping/store/request_syntax.h"

namespace rackscan::inventory {

class SqliteConnection;
class LocationIndex;

struct InventoryStoreOptions {
  // Read-only connections for queries, and so the queries run at once: 0 (default) = one per core available
  // to the process (affinity and a cgroup v2 CPU quota count), else 1..64. A query holds one for its duration;
  // more callers wait, asleep, first come first served. With no more queries running than cores, a running
  // query is not preempted by queued ones, which kept the p99 of CountItems at 32 clients within 2 ms on 2
  // cores, at the price of a hand-over (a context switch) per query under load (store/README.md). Each costs
  // up to SQLite's default page cache (2 MiB).
  int reader_connections = 0;
  // Read-only connections, queued the same way, for the reads that walk a whole session (ExportSession,
  // GetTrajectories, GetDiscrepancies), so that they never hold up the queries' connections. 1..64.
  int bulk_reader_connections = 2;
  // How long a write waits for another process holding the write lock before UNAVAILABLE.
  absl::Duration busy_timeout = absl::Seconds(5);
  // Run PRAGMA quick_check when opening an existing file (reads the whole file once; O(size)).
  bool check_integrity_on_open = true;
};

class InventoryStore {
 public:
  // Opens or creates the store at `path` (a file path; ":memory:" is refused because readers need to share
  // the file). A new or empty file gets the current schema; an older rackscan schema is migrated forward in
  // place. A file that is not an SQLite database, is corrupt, has no rackscan_schema table (another
  // application's database), has a newer schema version, has another program's rollback journal or cannot be
  // written is refused with FAILED_PRECONDITION and left untouched; so is a file another process holds open as
  // a store (the lock file `<path>.lock`). A file another program has locked is UNAVAILABLE.
  static absl::StatusOr<std::unique_ptr<InventoryStore>> Open(const std::string& path);
  static absl::StatusOr<std::unique_ptr<InventoryStore>> Open(const std::string& path,
                                                              const InventoryStoreOptions& options);
  ~InventoryStore();
  InventoryStore(const InventoryStore&) = delete;
  InventoryStore& operator=(const InventoryStore&) = delete;

  // The schema version of the open file (kCurrentSchemaVersion after Open).
  absl::StatusOr<int> SchemaVersion();

  // ---- Sessions ----
  // Starts an OPEN session under `parent` ("warehouses/{w}"). `session_id` "" generates one ("s1", "s2", ...
  // per store). FAILED_PRECONDITION when the warehouse already has an OPEN session for the same zone
  // (naming it); ALREADY_EXISTS when the id is taken. `zone` uses the code alphabet [A-Za-z0-9_.-] (it may be
  // ""); vehicle ids the one rule of common/vehicle_id.h.
  // The request checks of StartSession alone (names, zone, vehicle ids), without the store: INVALID_ARGUMENT.
  static absl::Status ValidateStartSession(absl::string_view parent, absl::string_view zone,
                                           const std::vector<std::string>& vehicle_ids,
                                           absl::string_view session_id = "");
  absl::StatusOr<SessionRecord> StartSession(absl::string_view parent, absl::string_view zone,
                                             const std::vector<std::string>& vehicle_ids,
                                             absl::string_view session_id = "", absl::Time now = absl::Now());
  absl::StatusOr<SessionRecord> GetSession(absl::string_view name);
  // Sessions of one warehouse in the order they were started. page_size 1..1000, 0 means 50.
  absl::StatusOr<Page<SessionRecord>> ListSessions(absl::string_view parent, int32_t page_size,
                                                   absl::string_view page_token);
  // Every OPEN session of every warehouse, oldest first: what a restarted service resumes.
  absl::StatusOr<std::vector<SessionRecord>> ListOpenSessions();
  // OPEN -> ENDED. FAILED_PRECONDITION when already ended, NOT_FOUND when unknown.
  absl::StatusOr<SessionRecord> EndSession(absl::string_view name, absl::Time now = absl::Now());
  // Removes an ENDED session and every row stored for it, in one transaction. FAILED_PRECONDITION for an OPEN
  // session (end it first), NOT_FOUND when unknown.
  absl::Status DeleteSession(absl::string_view name);
  // Adds vehicles to an OPEN session (a vehicle joining the fleet mid-session); known ones are ignored.
  absl::Status AddSessionVehicles(absl::string_view name, const std::vector<std::string>& vehicle_ids);

  // ---- Writes from the map creator ----
  // Applies one frame batch to an OPEN session in ONE transaction: all of it or none of it. Items get their
  // location code from the warehouse layout (the location whose cuboid contains the item centre).
  // INVALID_ARGUMENT for non-finite or negative sizes, confidences outside [0, 1], bad vehicle ids, points
  // for an object that is not in the session; FAILED_PRECONDITION when the session has ended.
  absl::Status ApplyFrameBatch(absl::string_view session, const FrameBatch& batch);

  // ---- Layout and expected counts (per warehouse, "warehouses/{w}") ----
  // Replaces the warehouse layout from a layout file (see warehouse_layout.h for the accepted JSON shapes and
  // CSV) and re-assigns the location codes of the items of the warehouse's OPEN sessions. A JSON "warehouse"
  // that differs from `parent` is INVALID_ARGUMENT. Returns the number of locations.
  absl::StatusOr<size_t> ImportLayoutJson(absl::string_view parent, absl::string_view json_text);
  absl::StatusOr<size_t> ImportLayoutCsv(absl::string_view parent, absl::string_view csv_text);
  absl::StatusOr<size_t> ImportLayout(absl::string_view parent, const WarehouseLayout& layout);
  absl::StatusOr<WarehouseLayout> GetLayout(absl::string_view parent);
  // The location code whose cuboid contains `point_m` (world frame), "" when none does.
  absl::StatusOr<std::string> AssignLocationCode(absl::string_view parent, const Eigen::Vector3d& point_m);
  // Replaces the warehouse's expected counts from a WMS CSV `location_code,expected_count`.
  absl::StatusOr<size_t> ImportExpectedCountsCsv(absl::string_view parent, absl::string_view csv_text);

  // ---- Queries ----
  // Items of a session, grouped (kUnspecified acts as kNone) and filtered with the ItemFilter grammar
  // (request_syntax.h). Counts come from maintained count tables unless min_confidence is given, which scans
  // the session's items above the threshold through an index.
  absl::StatusOr<CountResult> CountItems(absl::string_view session, GroupBy group_by, absl::string_view filter);
  // Items by object id, filtered as CountItems. page_size 1..1000, 0 means 100.
  absl::StatusOr<Page<ItemRecord>> ListItems(absl::string_view session, absl::string_view filter, int32_t page_size,
                                             absl::string_view page_token);
  // Uncertain areas by area id. page_size 1..1000, 0 means 100.
  absl::StatusOr<Page<UncertainAreaRecord>> ListUncertainAreas(absl::string_view session, int32_t page_size,
                                                               absl::string_view page_token);
  // Every location whose counted items differ from the expected count, by code. Expected counts come from
  // `expected_counts_csv` when given, else from ImportExpectedCountsCsv; a location counted but not expected
  // has expected 0. Items outside every location are not reported. FAILED_PRECONDITION when no expected
  // counts are available.
  absl::StatusOr<std::vector<Discrepancy>> GetDiscrepancies(absl::string_view session,
                                                            absl::string_view expected_counts_csv = "");
  // The session, its items and uncertain areas. CSV: header
  // `kind,id,location_code,rack,zone,x,y,z,length,width,height,yaw,confidence,observations,first_seen,last_seen,vehicle_id`
  // with kind item|uncertain_detection|uncertain_position, times RFC 3339. JSON: {"session": {...}, "items":
  // [...], "uncertain_areas": [...]}.
  absl::StatusOr<std::string> ExportSession(absl::string_view session, ExportFormat format);
  // The stored points of one item; NOT_FOUND when the item has none.
  absl::StatusOr<ObjectPoints> GetObjectPoints(absl::string_view session, int64_t object_id);
  // Pose samples of the session by vehicle then time; `vehicle_id` "" returns every vehicle.
  absl::StatusOr<std::vector<PoseSample>> GetTrajectories(absl::string_view session, absl::string_view vehicle_id = "");

 private:
  struct SessionKey {
    int64_t key = 0;
    SessionName name;
    SessionState state = SessionState::kOpen;
  };

  InventoryStore(std::string path, InventoryStoreOptions options);
  absl::Status Initialize();
  // Checks an existing, non-empty file before it is opened for writing; returns its rackscan schema version (0
  // for an SQLite file with nothing in it). Refuses another application's, a corrupt or a newer file.
  absl::StatusOr<int64_t> InspectExistingFile(SqliteConnection& connection);
  class WriterLock;
  // A first-come-first-served pool of read-only connections.
  class ReaderPool;
  // A connection of a pool, exclusively held until the lease is destroyed.
  class ReaderLease;
  ReaderLease AcquireReader();      // from the query pool
  ReaderLease AcquireBulkReader();  // from the bulk pool
  absl::StatusOr<SessionKey> LookUpSession(SqliteConnection& connection, absl::string_view name);
  absl::StatusOr<SessionRecord> ReadSession(SqliteConnection& connection, int64_t session_key);
  // The layout index of a warehouse (cached); caller holds write_mutex_.
  absl::StatusOr<std::shared_ptr<const LocationIndex>> LayoutIndexLocked(const std::string& warehouse);
  absl::Status ApplyBatchLocked(const SessionKey& session, const FrameBatch& batch);
  absl::Status ReassignLocationsLocked(const std::string& warehouse);

  const std::string path_;
  const InventoryStoreOptions options_;

  std::unique_ptr<WriterLock> writer_lock_;  // Held until after the writer has closed the file.
  std::mutex write_mutex_;
  std::unique_ptr<SqliteConnection> writer_;                                 // guarded by write_mutex_
  std::map<std::string, std::shared_ptr<const LocationIndex>> layout_cache_;  // guarded by write_mutex_

  std::unique_ptr<ReaderPool> query_readers_;  // fixed after Initialize
  std::unique_ptr<ReaderPool> bulk_readers_;   // fixed after Initialize
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_STORE_H_
