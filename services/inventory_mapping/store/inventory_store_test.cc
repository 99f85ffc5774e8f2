#include "services/inventory_mapping/store/inventory_store.h"

#include <fcntl.h>
#include <linux/fs.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/inventory_mapping/store/inventory_schema.h"
#include "services/inventory_mapping/store/request_syntax.h"
#include "services/inventory_mapping/store/warehouse_layout.h"

namespace rackscan::inventory {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr char kWarehouse[] = "warehouses/w1";

// Temporary directories made by the tests, removed when the test program ends.
std::vector<std::string>& TempDirs() {
  static std::vector<std::string>* dirs = new std::vector<std::string>;
  return *dirs;
}

class RemoveTempDirs : public ::testing::Environment {
 public:
  void TearDown() override {
    for (const std::string& dir : TempDirs()) std::filesystem::remove_all(dir);
  }
};
const ::testing::Environment* const kRemoveTempDirs = ::testing::AddGlobalTestEnvironment(new RemoveTempDirs);

std::string MakeTempDir() {
  std::string pattern = ::testing::TempDir() + "/inventory_store_test_XXXXXX";
  char* dir = mkdtemp(pattern.data());
  EXPECT_NE(dir, nullptr);
  TempDirs().push_back(pattern);
  return pattern;
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

void WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << bytes;
}

// Runs SQL on a file with the plain SQLite API (no InventoryStore), for hand-made databases.
void RunRawSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

int64_t RawQueryInt(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  int64_t value = -1;
  if (sqlite3_step(stmt) == SQLITE_ROW) value = sqlite3_column_int64(stmt, 0);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return value;
}

Cuboid Box(double x, double y, double z, double l = 1.0, double w = 1.0, double h = 1.0, double yaw = 0.0) {
  Cuboid cuboid;
  cuboid.center_m = Eigen::Vector3d(x, y, z);
  cuboid.size_m = Eigen::Vector3d(l, w, h);
  cuboid.yaw_rad = yaw;
  return cuboid;
}

// Two zones (A, B), two racks each, three locations per rack along +x: location k of rack r of zone Z is the
// 2 m cube centred at (2k + 1, 10 * zone_index + 4 * r + 1, 1), coded "Z-0r-1-k".
WarehouseLayout TestLayout() {
  WarehouseLayout layout;
  layout.warehouse = "w1";
  const char* zones[] = {"A", "B"};
  for (int zone = 0; zone < 2; ++zone) {
    for (int rack = 1; rack <= 2; ++rack) {
      const std::string rack_code = absl::StrCat(zones[zone], "-0", rack);
      layout.racks.push_back({rack_code, zones[zone], Box(3.0, 10.0 * zone + 4.0 * rack + 1.0, 1.0, 6.0, 2.0, 2.0)});
      for (int k = 0; k < 3; ++k) {
        layout.locations.push_back({absl::StrCat(rack_code, "-1-", k), rack_code, zones[zone],
                                    Box(2.0 * k + 1.0, 10.0 * zone + 4.0 * rack + 1.0, 1.0, 2.0, 2.0, 2.0)});
      }
    }
  }
  return layout;
}

ItemRecord Item(int64_t id, const Cuboid& cuboid, double confidence, absl::Time seen = absl::FromUnixSeconds(1000)) {
  ItemRecord item;
  item.object_id = id;
  item.cuboid = cuboid;
  item.confidence = confidence;
  item.observations = 3;
  item.first_seen = seen;
  item.last_seen = seen + absl::Seconds(1);
  item.vehicle_id = "agv-1";
  return item;
}

class InventoryStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir();
    path_ = dir_ + "/inventory.db";
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
  }

  std::string StartSession(absl::string_view zone = "") {
    absl::StatusOr<SessionRecord> session = store_->StartSession(kWarehouse, zone, {"agv-1", "agv-2"});
    EXPECT_TRUE(session.ok()) << session.status();
    return session.ok() ? session->name : "";
  }

  std::string dir_;
  std::string path_;
  std::unique_ptr<InventoryStore> store_;
};

// ---- Opening, schema, refusals ----

TEST_F(InventoryStoreTest, NewFileGetsTheCurrentSchemaInWalMode) {
  absl::StatusOr<int> version = store_->SchemaVersion();
  ASSERT_TRUE(version.ok()) << version.status();
  EXPECT_EQ(*version, kCurrentSchemaVersion);
  store_.reset();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &stmt, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)), "wal");
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  EXPECT_EQ(RawQueryInt(path_, "PRAGMA application_id"), kSqliteApplicationId);
}

TEST(InventoryStoreOpenTest, MigratesAVersionOneDatabaseAndBackfillsTheCounts) {
  const std::string path = MakeTempDir() + "/v1.db";
  ASSERT_EQ(Migrations()[0].to_version, 1);
  RunRawSql(path, Migrations()[0].sql);
  RunRawSql(path,
            "INSERT INTO sessions (session_key, warehouse, session_id, zone, state, start_ns) VALUES "
            "(1, 'w1', 'old', '', 1, 0);"
            "INSERT INTO items VALUES (1, 1, 1, 5, 1, 1, 1, 1, 0, 0.9, 2, 0, 0, 'agv-1', 'A-01-1-0', 'A-01', 'A');"
            "INSERT INTO items VALUES (1, 2, 3, 5, 1, 1, 1, 1, 0, 0.8, 2, 0, 0, 'agv-1', 'A-01-1-1', 'A-01', 'A');"
            "INSERT INTO items VALUES (1, 3, 1, 15, 1, 1, 1, 1, 0, 0.7, 2, 0, 0, 'agv-1', 'B-01-1-0', 'B-01', 'B');"
            "INSERT INTO uncertain_areas VALUES (1, -1, 1, 0, 0, 0, 1, 1, 1, 0, 0.2, 'agv-1', 0);");
  ASSERT_EQ(RawQueryInt(path, "SELECT version FROM rackscan_schema"), 1);

  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ(*(*store)->SchemaVersion(), kCurrentSchemaVersion);
  absl::StatusOr<SessionRecord> session = (*store)->GetSession("warehouses/w1/sessions/old");
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_EQ(session->counted_items, 3u);
  EXPECT_EQ(session->uncertain_areas, 1u);
  // The next ids (v5) are set from the rows there: items 1..3, area -1.
  EXPECT_EQ(session->next_item_id, 4);
  EXPECT_EQ(session->next_area_id, 2);
  absl::StatusOr<CountResult> by_zone = (*store)->CountItems(session->name, GroupBy::kZone, "");
  ASSERT_TRUE(by_zone.ok()) << by_zone.status();
  ASSERT_EQ(by_zone->counts.size(), 2u);
  EXPECT_EQ(by_zone->counts[0].key, "A");
  EXPECT_EQ(by_zone->counts[0].count, 2u);
  EXPECT_EQ(by_zone->counts[1].key, "B");
  EXPECT_EQ(by_zone->counts[1].count, 1u);
  // The confidence bands (v3) are backfilled too: 0.9 and 0.8 in zone A, 0.7 in zone B.
  absl::StatusOr<CountResult> confident = (*store)->CountItems(session->name, GroupBy::kZone, "min_confidence=0.8");
  ASSERT_TRUE(confident.ok()) << confident.status();
  ASSERT_EQ(confident->counts.size(), 1u);
  EXPECT_EQ(confident->counts[0].key, "A");
  EXPECT_EQ(confident->counts[0].count, 2u);
  EXPECT_EQ((*store)->CountItems(session->name, GroupBy::kRack, "min_confidence=0.7")->total, 3u);
  // The migrated file keeps counting through the triggers.
  FrameBatch batch;
  batch.delete_item_ids = {1};
  ASSERT_TRUE((*store)->ApplyFrameBatch(session->name, batch).ok());
  EXPECT_EQ((*store)->CountItems(session->name, GroupBy::kNone, "zone=A")->total, 1u);
  EXPECT_EQ((*store)->CountItems(session->name, GroupBy::kNone, "min_confidence=0.8")->total, 1u);
}

TEST(InventoryStoreOpenTest, RefusesRandomBytesAndLeavesThemUntouched) {
  const std::string path = MakeTempDir() + "/random.db";
  std::mt19937 random(7);
  std::string bytes(8192, '\0');
  for (char& c : bytes) c = static_cast<char>(random() & 0xff);
  WriteFileBytes(path, bytes);
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("not an SQLite database"));
  EXPECT_THAT(store.status().message(), HasSubstr("not modified"));
  EXPECT_EQ(ReadFileBytes(path), bytes);
}

TEST(InventoryStoreOpenTest, RefusesAnotherApplicationsDatabaseAndLeavesItUntouched) {
  const std::string path = MakeTempDir() + "/crm.db";
  RunRawSql(path, "CREATE TABLE customers (id INTEGER PRIMARY KEY, name TEXT); INSERT INTO customers VALUES (1, 'x');");
  const std::string before = ReadFileBytes(path);
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("another application"));
  EXPECT_THAT(store.status().message(), HasSubstr("customers"));
  EXPECT_EQ(ReadFileBytes(path), before);
}

TEST(InventoryStoreOpenTest, RefusesANewerSchemaVersionAndLeavesTheFileUntouched) {
  const std::string path = MakeTempDir() + "/newer.db";
  {
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
  }
  RunRawSql(path, "UPDATE rackscan_schema SET version = 99;");
  const std::string before = ReadFileBytes(path);
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("schema version 99, newer"));
  EXPECT_EQ(ReadFileBytes(path), before);
}

TEST(InventoryStoreOpenTest, RefusesACorruptedRackscanDatabaseAndLeavesItUntouched) {
  const std::string path = MakeTempDir() + "/corrupt.db";
  {
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    const std::string session = (*store)->StartSession(kWarehouse, "", {})->name;
    FrameBatch batch;
    for (int64_t id = 0; id < 500; ++id) {
      ItemRecord item;
      item.object_id = id;
      item.cuboid.size_m = Eigen::Vector3d(1, 1, 1);
      item.confidence = 0.5;
      batch.upsert_items.push_back(item);
    }
    ASSERT_TRUE((*store)->ApplyFrameBatch(session, batch).ok());
  }  // closing checkpoints the WAL into the main file
  std::string bytes = ReadFileBytes(path);
  constexpr size_t kPageBytes = 4096;
  ASSERT_GT(bytes.size(), 8 * kPageBytes);
  std::mt19937 random(11);
  for (size_t i = 4 * kPageBytes; i < 8 * kPageBytes; ++i) bytes[i] = static_cast<char>(random() & 0xff);
  WriteFileBytes(path, bytes);
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("not modified"));
  EXPECT_EQ(ReadFileBytes(path), bytes);
}

TEST(InventoryStoreOpenTest, OneStoreAtATimeWritesAFile) {
  const std::string path = MakeTempDir() + "/one.db";
  absl::StatusOr<std::unique_ptr<InventoryStore>> first = InventoryStore::Open(path);
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<std::unique_ptr<InventoryStore>> second = InventoryStore::Open(path);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(second.status().message(), HasSubstr("in use by another process (pid " + std::to_string(getpid())));
  EXPECT_THAT(second.status().message(), HasSubstr(std::filesystem::weakly_canonical(path).string() + ".lock"));
  // Nor through another path to the same file.
  const std::string link = std::filesystem::path(path).parent_path().string() + "/link.db";
  std::filesystem::create_symlink(path, link);
  EXPECT_EQ(InventoryStore::Open(link).status().code(), absl::StatusCode::kFailedPrecondition);
  first->reset();
  EXPECT_TRUE(InventoryStore::Open(path).ok());
}

TEST(InventoryStoreOpenTest, RefusesAnotherApplicationsWalDatabaseAndKeepsItsWal) {
  const std::string dir = MakeTempDir();
  const std::string original = dir + "/app.db";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(original.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "PRAGMA journal_mode = WAL; PRAGMA wal_autocheckpoint = 0; CREATE TABLE orders (id INTEGER); "
                         "INSERT INTO orders VALUES (1), (2), (3);",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  // Copied while the application has it open: its rows are in the WAL, not yet in the file.
  const std::string path = dir + "/copy.db";
  std::filesystem::copy_file(original, path);
  std::filesystem::copy_file(original + "-wal", path + "-wal");
  sqlite3_close(db);
  const std::string file_before = ReadFileBytes(path);
  const std::string wal_before = ReadFileBytes(path + "-wal");
  ASSERT_FALSE(wal_before.empty());
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(store.status().message(), HasSubstr("another application"));
  EXPECT_THAT(store.status().message(), HasSubstr("orders"));
  EXPECT_EQ(ReadFileBytes(path), file_before);
  ASSERT_TRUE(std::filesystem::exists(path + "-wal"));
  EXPECT_EQ(ReadFileBytes(path + "-wal"), wal_before);
}

TEST(InventoryStoreOpenTest, RefusesAFileWithARollbackJournal) {
  const std::string path = MakeTempDir() + "/journal.db";
  RunRawSql(path, "CREATE TABLE t (x INTEGER);");
  WriteFileBytes(path + "-journal", std::string(512, 'j'));
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("rollback journal"));
  EXPECT_EQ(ReadFileBytes(path + "-journal"), std::string(512, 'j'));
}

TEST(InventoryStoreOpenTest, AFileAnotherProgramHasLockedIsUnavailableNotCorrupt) {
  const std::string path = MakeTempDir() + "/locked.db";
  ASSERT_TRUE(InventoryStore::Open(path).ok());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA locking_mode = EXCLUSIVE; BEGIN EXCLUSIVE;", nullptr, nullptr, nullptr), SQLITE_OK);
  InventoryStoreOptions options;
  options.busy_timeout = absl::Milliseconds(50);
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path, options);
  sqlite3_exec(db, "COMMIT;", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable) << store.status();
  EXPECT_THAT(store.status().message(), HasSubstr("locked by another program"));
  EXPECT_TRUE(InventoryStore::Open(path).ok());
}

// SQLite opens a file it may not write read-only, without an error. As root, file modes do not stop a write, so
// the immutable attribute does it there (where the file system has one).
TEST(InventoryStoreOpenTest, RefusesAFileItCannotWrite) {
  const std::string path = MakeTempDir() + "/readonly.db";
  {
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
  }
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
  bool made_read_only = false;
  int fd = -1;
  if (geteuid() != 0) {
    made_read_only = chmod(path.c_str(), 0444) == 0;
  } else {
    fd = open(path.c_str(), O_RDONLY);
    int flags = 0;
    made_read_only = fd >= 0 && ioctl(fd, FS_IOC_GETFLAGS, &flags) == 0 &&
                     (flags |= FS_IMMUTABLE_FL, ioctl(fd, FS_IOC_SETFLAGS, &flags) == 0);
  }
  if (!made_read_only) {
    if (fd >= 0) close(fd);
    GTEST_SKIP() << "this file system cannot make " << path << " read-only for this user";
  }
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  if (fd >= 0) {
    int flags = 0;
    ioctl(fd, FS_IOC_GETFLAGS, &flags);
    flags &= ~FS_IMMUTABLE_FL;
    ioctl(fd, FS_IOC_SETFLAGS, &flags);
    close(fd);
  } else {
    chmod(path.c_str(), 0644);
  }
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("read-only"));
}

TEST(InventoryStoreOpenTest, RefusesPathsReadersCannotShareAndBadOptions) {
  EXPECT_EQ(InventoryStore::Open(":memory:").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(InventoryStore::Open("").status().code(), absl::StatusCode::kInvalidArgument);
  InventoryStoreOptions options;
  options.reader_connections = -1;
  EXPECT_EQ(InventoryStore::Open(MakeTempDir() + "/x.db", options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.reader_connections = 65;
  EXPECT_EQ(InventoryStore::Open(MakeTempDir() + "/x.db", options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.reader_connections = 0;
  options.bulk_reader_connections = 0;
  EXPECT_EQ(InventoryStore::Open(MakeTempDir() + "/x.db", options).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(InventoryStore::Open("/nonexistent-dir/sub/x.db").status().code(), absl::StatusCode::kFailedPrecondition);
}

// ---- Sessions ----

TEST_F(InventoryStoreTest, StartGetAndEndASessionWithTheRightStatusCodes) {
  absl::StatusOr<SessionRecord> started =
      store_->StartSession(kWarehouse, "A", {"agv-2", "agv-1"}, "", absl::FromUnixSeconds(100));
  ASSERT_TRUE(started.ok()) << started.status();
  EXPECT_EQ(started->name, "warehouses/w1/sessions/s1");
  EXPECT_EQ(started->state, SessionState::kOpen);
  EXPECT_THAT(started->vehicle_ids, ElementsAre("agv-1", "agv-2"));
  EXPECT_FALSE(started->end_time.has_value());

  absl::StatusOr<SessionRecord> second = store_->StartSession(kWarehouse, "A", {});
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(second.status().message(), HasSubstr("warehouses/w1/sessions/s1"));
  EXPECT_TRUE(store_->StartSession(kWarehouse, "B", {}).ok()) << "another zone may count at the same time";
  EXPECT_EQ(store_->StartSession(kWarehouse, "", {}, "s1").status().code(), absl::StatusCode::kAlreadyExists);

  absl::StatusOr<SessionRecord> got = store_->GetSession(started->name);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->zone, "A");
  EXPECT_EQ(got->start_time, absl::FromUnixSeconds(100));

  ASSERT_TRUE(store_->AddSessionVehicles(started->name, {"agv-3", "agv-1"}).ok());
  EXPECT_THAT(store_->GetSession(started->name)->vehicle_ids, ElementsAre("agv-1", "agv-2", "agv-3"));
  EXPECT_EQ(store_->AddSessionVehicles(started->name, {"bad id"}).code(), absl::StatusCode::kInvalidArgument);

  absl::StatusOr<SessionRecord> ended = store_->EndSession(started->name, absl::FromUnixSeconds(200));
  ASSERT_TRUE(ended.ok()) << ended.status();
  EXPECT_EQ(ended->state, SessionState::kEnded);
  EXPECT_EQ(ended->end_time, absl::FromUnixSeconds(200));
  EXPECT_EQ(store_->EndSession(started->name).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store_->AddSessionVehicles(started->name, {"agv-4"}).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store_->EndSession("warehouses/w1/sessions/nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->GetSession("warehouses/w2/sessions/s1").status().code(), absl::StatusCode::kNotFound);
  for (const char* bad : {"", "sessions/s1", "warehouses/w1/sessions/", "warehouses/w 1/sessions/s1",
                          "warehouses/w1/sessions/s1/items", "warehouses//sessions/s1", "warehouses/w1/session/s1"}) {
    EXPECT_EQ(store_->GetSession(bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_EQ(store_->StartSession("warehouses/w1/x", "", {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->StartSession(kWarehouse, "bad zone", {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->StartSession(kWarehouse, "C", {"agv 1"}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(InventoryStoreTest, ListSessionsPagesWithOpaqueTokensAndRejectsAbuse) {
  std::vector<std::string> names;
  for (int i = 0; i < 5; ++i) {
    names.push_back(StartSession());
    ASSERT_TRUE(store_->EndSession(names.back()).ok());
  }
  ASSERT_TRUE(store_->StartSession("warehouses/other", "", {}).ok());
  std::vector<std::string> listed;
  std::string token;
  int pages = 0;
  do {
    absl::StatusOr<Page<SessionRecord>> page = store_->ListSessions(kWarehouse, 2, token);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const SessionRecord& session : page->entries) listed.push_back(session.name);
    token = page->next_page_token;
    ++pages;
  } while (!token.empty() && pages < 10);
  EXPECT_EQ(listed, names);
  EXPECT_EQ(pages, 3);

  EXPECT_EQ(store_->ListSessions(kWarehouse, -1, "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListSessions(kWarehouse, 1001, "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListSessions(kWarehouse, 1000, "").status().code(), absl::StatusCode::kOk);
  EXPECT_EQ(store_->ListSessions(kWarehouse, 0, "")->entries.size(), 5u);
  EXPECT_EQ(store_->ListSessions(kWarehouse, 2, "garbage!").status().code(), absl::StatusCode::kInvalidArgument);
  const std::string first_token = store_->ListSessions(kWarehouse, 2, "")->next_page_token;
  EXPECT_EQ(store_->ListSessions("warehouses/other", 2, first_token).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListSessions("warehouses/", 2, "").status().code(), absl::StatusCode::kInvalidArgument);
}

// ---- Writes and counts ----

TEST_F(InventoryStoreTest, AssignsLocationCodesFromTheLayoutByCentreContainment) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  EXPECT_EQ(*store_->AssignLocationCode(kWarehouse, Eigen::Vector3d(3.2, 5.5, 0.5)), "A-01-1-1");
  EXPECT_EQ(*store_->AssignLocationCode(kWarehouse, Eigen::Vector3d(1.0, 15.0, 1.0)), "B-01-1-0");
  EXPECT_EQ(*store_->AssignLocationCode(kWarehouse, Eigen::Vector3d(1.0, 7.0, 1.0)), "") << "between racks";
  EXPECT_EQ(*store_->AssignLocationCode(kWarehouse, Eigen::Vector3d(1.0, 5.0, 2.5)), "") << "above the location";
  EXPECT_EQ(*store_->AssignLocationCode("warehouses/empty", Eigen::Vector3d(1, 5, 1)), "");

  const std::string session = StartSession();
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1.1, 5.0, 1.0), 0.9), Item(2, Box(50, 50, 1), 0.9)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  absl::StatusOr<Page<ItemRecord>> items = store_->ListItems(session, "", 0, "");
  ASSERT_TRUE(items.ok()) << items.status();
  ASSERT_EQ(items->entries.size(), 2u);
  EXPECT_EQ(items->entries[0].location_code, "A-01-1-0");
  EXPECT_EQ(items->entries[0].rack, "A-01");
  EXPECT_EQ(items->entries[0].zone, "A");
  EXPECT_EQ(items->entries[0].name, session + "/items/1");
  EXPECT_EQ(items->entries[1].location_code, "");
}

TEST_F(InventoryStoreTest, ImportingALayoutLaterReassignsTheItemsOfOpenSessions) {
  const std::string session = StartSession();
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1.1, 5.0, 1.0), 0.9)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  EXPECT_EQ(store_->CountItems(session, GroupBy::kLocation, "")->counts[0].key, "");
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  absl::StatusOr<CountResult> counts = store_->CountItems(session, GroupBy::kLocation, "");
  ASSERT_TRUE(counts.ok());
  ASSERT_EQ(counts->counts.size(), 1u);
  EXPECT_EQ(counts->counts[0].key, "A-01-1-0");
}

// A layout imported again that keeps a location's code but puts it in another rack and zone moves the items
// there (until 2026-12-25 only a changed code moved them, and counts by rack or zone stayed on the old ones).
TEST_F(InventoryStoreTest, ALocationThatKeepsItsCodeButChangesRackAndZoneMovesItsItems) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1.1, 5.0, 1.0), 0.9)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  WarehouseLayout moved = TestLayout();
  for (LayoutLocation& location : moved.locations) {
    if (location.rack == "A-01") {
      location.rack = "C-01";
      location.zone = "C";
    }
  }
  moved.racks.push_back({"C-01", "C", moved.racks[0].footprint});
  moved.racks.erase(moved.racks.begin());
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, moved).ok());
  absl::StatusOr<CountResult> by_zone = store_->CountItems(session, GroupBy::kZone, "");
  ASSERT_TRUE(by_zone.ok()) << by_zone.status();
  ASSERT_EQ(by_zone->counts.size(), 1u);
  EXPECT_EQ(by_zone->counts[0].key, "C");
  absl::StatusOr<CountResult> in_rack = store_->CountItems(session, GroupBy::kNone, "rack=C-01");
  ASSERT_TRUE(in_rack.ok()) << in_rack.status();
  ASSERT_EQ(in_rack->counts.size(), 1u);
  EXPECT_EQ(in_rack->counts[0].count, 1u);
}

// Counts are kept per rack, so a rack split over two zones is refused, and so is a location too long for the
// layout's index (20 km exhausted the memory). Nothing is imported then.
TEST_F(InventoryStoreTest, RefusesARackInTwoZonesAndALocationLongerThanAStorageBay) {
  WarehouseLayout split = TestLayout();
  split.locations[1].zone = "B";
  absl::Status status = store_->ImportLayout(kWarehouse, split).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), HasSubstr("rack 'A-01' is in zone 'A'"));
  WarehouseLayout huge = TestLayout();
  huge.locations[0].cuboid.size_m.x() = 2.0e4;
  status = store_->ImportLayout(kWarehouse, huge).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), HasSubstr("A-01-1-0"));
  EXPECT_EQ(store_->GetLayout(kWarehouse)->locations.size(), 0u);
}

// Brute-force reference for CountItems over the test's own record of what is stored.
struct Expected {
  std::string location, rack, zone;
  double confidence;
};

bool MatchesCode(const std::optional<CodeMatch>& match, const std::string& value) {
  if (!match) return true;
  return match->prefix ? absl::StartsWith(value, match->value) : value == match->value;
}

std::map<std::string, uint64_t> ReferenceCounts(const std::map<int64_t, Expected>& items, GroupBy group_by,
                                                const std::string& filter_text) {
  const ItemFilter filter = *ParseItemFilter(filter_text);
  std::map<std::string, uint64_t> counts;
  for (const auto& [id, item] : items) {
    if (!MatchesCode(filter.zone, item.zone) || !MatchesCode(filter.rack, item.rack) ||
        !MatchesCode(filter.location, item.location)) {
      continue;
    }
    if (filter.min_confidence && item.confidence < *filter.min_confidence) continue;
    const std::string key = group_by == GroupBy::kZone       ? item.zone
                            : group_by == GroupBy::kRack     ? item.rack
                            : group_by == GroupBy::kLocation ? item.location
                                                             : "";
    ++counts[key];
  }
  return counts;
}

TEST_F(InventoryStoreTest, CountItemsMatchesABruteForceCountThroughUpsertsMovesAndDeletes) {
  const WarehouseLayout layout = TestLayout();
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, layout).ok());
  const std::string session = StartSession();
  std::mt19937 random(42);
  std::uniform_int_distribution<int> pick_location(0, static_cast<int>(layout.locations.size()));  // last = outside
  std::uniform_int_distribution<int64_t> pick_id(1, 120);
  std::uniform_real_distribution<double> confidence(0.3, 1.0);
  std::map<int64_t, Expected> reference;
  for (int round = 0; round < 30; ++round) {
    FrameBatch batch;
    std::set<int64_t> touched;
    for (int i = 0; i < 12; ++i) {
      const int64_t id = pick_id(random);
      if (!touched.insert(id).second) continue;
      const int where = pick_location(random);
      Expected expected;
      Cuboid cuboid = Box(100.0, 100.0, 1.0, 0.5, 0.5, 0.5);
      if (where < static_cast<int>(layout.locations.size())) {
        const LayoutLocation& location = layout.locations[where];
        cuboid.center_m = location.cuboid.center_m + Eigen::Vector3d(0.3, -0.2, -0.4);
        expected = {location.location_code, location.rack, location.zone, 0.0};
      }
      expected.confidence = std::round(confidence(random) * 100.0) / 100.0;
      // Some one double off a whole hundredth, on either side of a threshold written as one.
      if (id % 7 == 0) {
        expected.confidence = std::nextafter(expected.confidence, 0.0);
      } else if (id % 11 == 0 && expected.confidence < 1.0) {
        expected.confidence = std::nextafter(expected.confidence, 1.0);
      }
      batch.upsert_items.push_back(Item(id, cuboid, expected.confidence));
      reference[id] = expected;
    }
    for (int i = 0; i < 3; ++i) {
      const int64_t id = pick_id(random);
      if (touched.count(id)) continue;
      batch.delete_item_ids.push_back(id);
      reference.erase(id);
    }
    ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  }
  ASSERT_GT(reference.size(), 40u);
  const std::vector<std::string> filters = {
      "", "zone=A", "zone=B*", "rack=A-02", "rack=B*", "location=A-01-1-2", "location=A-0*", "location=*",
      "min_confidence=0.75", "zone=A AND min_confidence=0.5", "rack=A-01 AND location=A-01-1-1",
      "zone=B AND rack=B-0* AND min_confidence=0.9", "zone=Z",
      // Thresholds on band edges, which the band counts answer alone (0.75, 0.5, 0.9 above), and near them (the
      // confidences are whole hundredths or one double off one, and 0.29 * 100 and 0.57 * 100 are just under 29
      // and 57 in binary, so 0.29 shares band 28 with 0.28), inside a band, at the ends, and with every code
      // term the band counts serve.
      "min_confidence=0.29", "min_confidence=0.57", "min_confidence=0", "min_confidence=1",
      "min_confidence=0.999", "min_confidence=0.905", "min_confidence=0.3", "zone=A AND min_confidence=0.64",
      "rack=A-01 AND min_confidence=0.5", "rack=A* AND min_confidence=0.57",
      "zone=A AND rack=A-0* AND min_confidence=0.31", "zone=B* AND min_confidence=0.3",
      "location=A-0* AND min_confidence=0.6"};
  for (GroupBy group_by : {GroupBy::kNone, GroupBy::kZone, GroupBy::kRack, GroupBy::kLocation}) {
    for (const std::string& filter : filters) {
      absl::StatusOr<CountResult> result = store_->CountItems(session, group_by, filter);
      ASSERT_TRUE(result.ok()) << result.status();
      std::map<std::string, uint64_t> expected = ReferenceCounts(reference, group_by, filter);
      std::map<std::string, uint64_t> got;
      uint64_t expected_total = 0;
      for (const auto& [key, count] : expected) expected_total += count;
      for (const ItemCount& count : result->counts) {
        if (group_by == GroupBy::kNone && count.count == 0) continue;
        got[count.key] = count.count;
      }
      EXPECT_EQ(got, expected) << "group_by " << static_cast<int>(group_by) << " filter '" << filter << "'";
      EXPECT_EQ(result->total, expected_total) << "filter '" << filter << "'";
    }
  }
  EXPECT_EQ(store_->GetSession(session)->counted_items, reference.size());
}

TEST_F(InventoryStoreTest, MalformedFiltersAreInvalidArgumentsThatNameTheBadPart) {
  const std::string session = StartSession();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"colour=red", "unknown filter key 'colour'"},
      {"zone", "'zone' is not of the form key=value"},
      {"zone=A AND zone=B", "'zone' appears more than once"},
      {"min_confidence=1.5", "min_confidence=1.5"},
      {"min_confidence=high", "min_confidence=high"},
      {"min_confidence=+0.5", "min_confidence=+0.5"},
      {"min_confidence=0x0.8p0", "min_confidence=0x0.8p0"},
      {"min_confidence=5e-1", "min_confidence=5e-1"},
      {"min_confidence=0.5\t", "min_confidence=0.5"},
      {"min_confidence=0.5.1", "min_confidence=0.5.1"},
      {"zone=A*B", "zone=A*B"},
      {"zone=A and rack=B", "zone=A and rack=B"},
      {"zone=", "zone needs a value"},
      {"zone=A AND ", "'' is not of the form"},
      {"=A", "'=A' is not of the form"},
  };
  for (const auto& [filter, expected_message] : cases) {
    absl::StatusOr<CountResult> result = store_->CountItems(session, GroupBy::kNone, filter);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument) << filter;
    EXPECT_THAT(result.status().message(), HasSubstr(expected_message)) << filter;
    EXPECT_EQ(store_->ListItems(session, filter, 10, "").status().code(), absl::StatusCode::kInvalidArgument);
  }
  EXPECT_EQ(store_->CountItems("warehouses/w1/sessions/none", GroupBy::kZone, "").status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->CountItems("nonsense", GroupBy::kZone, "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->CountItems(session, static_cast<GroupBy>(9), "").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(InventoryStoreTest, ListItemsPagesThroughAFilteredSessionAndRefusesForeignTokens) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  FrameBatch batch;
  for (int64_t id = 1; id <= 25; ++id) {
    batch.upsert_items.push_back(Item(id, Box(id % 2 == 0 ? 1.0 : 3.0, 5.0, 1.0), 0.5 + 0.01 * id));
  }
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  std::vector<int64_t> ids;
  std::string token;
  int pages = 0;
  do {
    absl::StatusOr<Page<ItemRecord>> page = store_->ListItems(session, "location=A-01-1-0", 4, token);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const ItemRecord& item : page->entries) ids.push_back(item.object_id);
    token = page->next_page_token;
    ++pages;
  } while (!token.empty() && pages < 20);
  EXPECT_EQ(ids, (std::vector<int64_t>{2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24}));
  EXPECT_EQ(pages, 3);
  const std::string token_of_filter = store_->ListItems(session, "location=A-01-1-0", 4, "")->next_page_token;
  EXPECT_EQ(store_->ListItems(session, "location=A-01-1-1", 4, token_of_filter).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListItems(session, "", 1001, "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListItems(session, "", -5, "").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListItems(session, "", 0, "")->entries.size(), 25u);
}

TEST_F(InventoryStoreTest, UncertainAreasOfBothKindsAreStoredListedAndDeleted) {
  const std::string session = StartSession();
  FrameBatch batch;
  for (int64_t id = -1; id >= -7; --id) {
    UncertainAreaRecord area;
    area.area_id = id;
    area.cuboid = Box(static_cast<double>(-id), 2.0, 0.5);
    area.kind = id % 2 == 0 ? UncertaintyKind::kPosition : UncertaintyKind::kDetection;
    area.confidence = 0.3;
    area.vehicle_id = "agv-2";
    batch.upsert_uncertain_areas.push_back(area);
  }
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  FrameBatch removal;
  removal.delete_uncertain_area_ids = {-3, -100};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, removal).ok());
  EXPECT_EQ(store_->GetSession(session)->uncertain_areas, 6u);
  std::vector<int64_t> ids;
  std::set<UncertaintyKind> kinds;
  std::string token;
  do {
    absl::StatusOr<Page<UncertainAreaRecord>> page = store_->ListUncertainAreas(session, 4, token);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const UncertainAreaRecord& area : page->entries) {
      ids.push_back(area.area_id);
      kinds.insert(area.kind);
    }
    token = page->next_page_token;
  } while (!token.empty());
  EXPECT_EQ(ids, (std::vector<int64_t>{-7, -6, -5, -4, -2, -1}));
  EXPECT_EQ(kinds.size(), 2u);
  EXPECT_EQ(store_->ListUncertainAreas(session, 2000, "").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(InventoryStoreTest, ABadBatchChangesNothing) {
  const std::string session = StartSession();
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1, 5, 1), 0.9)};
  ObjectPoints points;
  points.object_id = 77;  // not an item
  points.points_m = {Eigen::Vector3f(1, 2, 3)};
  batch.object_points = {points};
  absl::Status status = store_->ApplyFrameBatch(session, batch);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("object 77"));
  EXPECT_EQ(store_->GetSession(session)->counted_items, 0u);

  FrameBatch nan_batch;
  nan_batch.upsert_items = {Item(1, Box(std::nan(""), 5, 1), 0.9)};
  EXPECT_EQ(store_->ApplyFrameBatch(session, nan_batch).code(), absl::StatusCode::kInvalidArgument);
  FrameBatch confidence_batch;
  confidence_batch.upsert_items = {Item(1, Box(1, 5, 1), 1.5)};
  EXPECT_EQ(store_->ApplyFrameBatch(session, confidence_batch).code(), absl::StatusCode::kInvalidArgument);
  FrameBatch pose_batch;
  pose_batch.poses = {PoseSample{"", absl::FromUnixSeconds(1), Pose2{}}};
  EXPECT_EQ(store_->ApplyFrameBatch(session, pose_batch).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ApplyFrameBatch("warehouses/w1/sessions/zzz", FrameBatch{}).code(), absl::StatusCode::kNotFound);

  ASSERT_TRUE(store_->EndSession(session).ok());
  FrameBatch late;
  late.upsert_items = {Item(2, Box(1, 5, 1), 0.9)};
  EXPECT_EQ(store_->ApplyFrameBatch(session, late).code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(InventoryStoreTest, ObjectPointsAndTrajectoriesRoundTrip) {
  const std::string session = StartSession();
  FrameBatch batch;
  batch.upsert_items = {Item(5, Box(1, 5, 1), 0.9)};
  ObjectPoints points;
  points.object_id = 5;
  points.voxel_size_m = 0.05;
  for (int i = 0; i < 100; ++i) points.points_m.emplace_back(0.01f * i, -0.5f * i, 1.25f);
  batch.object_points = {points};
  for (int i = 0; i < 4; ++i) {
    batch.poses.push_back({i % 2 ? "agv-2" : "agv-1", absl::FromUnixMillis(1000 + i), Pose2{1.0 * i, 2.0, 0.1 * i}});
  }
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  absl::StatusOr<ObjectPoints> stored = store_->GetObjectPoints(session, 5);
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_DOUBLE_EQ(stored->voxel_size_m, 0.05);
  ASSERT_EQ(stored->points_m.size(), 100u);
  EXPECT_EQ(stored->points_m[37], points.points_m[37]);
  EXPECT_EQ(store_->GetObjectPoints(session, 6).status().code(), absl::StatusCode::kNotFound);

  absl::StatusOr<std::vector<PoseSample>> agv2 = store_->GetTrajectories(session, "agv-2");
  ASSERT_TRUE(agv2.ok()) << agv2.status();
  ASSERT_EQ(agv2->size(), 2u);
  EXPECT_EQ((*agv2)[0].stamp, absl::FromUnixMillis(1001));
  EXPECT_DOUBLE_EQ((*agv2)[1].pose.x_m, 3.0);
  EXPECT_EQ(store_->GetTrajectories(session)->size(), 4u);

  // Deleting the item deletes its points.
  FrameBatch removal;
  removal.delete_item_ids = {5};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, removal).ok());
  EXPECT_EQ(store_->GetObjectPoints(session, 5).status().code(), absl::StatusCode::kNotFound);
}

// ---- Layout files, expected counts, discrepancies, export ----

TEST(WarehouseLayoutTest, ParsesTheDocumentedJsonShape) {
  const std::string json = R"({"warehouse": "w1", "locations": [
      {"code": "A-01-2-3", "rack": "A-01", "zone": "A",
       "cuboid": {"center": [1.0, 2.0, 3.0], "size": [2.7, 1.1, 1.6], "yaw": 0.5}},
      {"code": "B-07-1-1", "cuboid": {"center": [5, 6, 0.8], "size": [1, 1, 1]}}]})";
  absl::StatusOr<WarehouseLayout> layout = ParseLayoutJson(json);
  ASSERT_TRUE(layout.ok()) << layout.status();
  EXPECT_EQ(layout->warehouse, "w1");
  ASSERT_EQ(layout->locations.size(), 2u);
  EXPECT_EQ(layout->locations[0].location_code, "A-01-2-3");
  EXPECT_DOUBLE_EQ(layout->locations[0].cuboid.size_m.x(), 2.7);
  EXPECT_DOUBLE_EQ(layout->locations[0].cuboid.yaw_rad, 0.5);
  EXPECT_EQ(layout->locations[1].rack, "B-07") << "derived from the code";
  EXPECT_EQ(layout->locations[1].zone, "B");
}

TEST(WarehouseLayoutTest, ParsesTheSimulatorLayoutFormat) {
  const std::string json = R"({"format": "rackscan.warehouse_layout.v1", "frame": "map",
      "racks": [{"rack": 1, "front_aisle": 1, "back_aisle": 2,
                 "footprint": {"center_m": [10, 3, 2.4], "size_m": [10.8, 1.1, 4.8], "yaw_rad": 0}}],
      "locations": [{"location_code": "A01-R01-L1-B01", "aisle": 1, "rack": 1, "level": 1, "bin": 1,
                     "volume": {"center_m": [5.95, 3, 0.8], "size_m": [2.7, 1.1, 1.5], "yaw_rad": 0}}]})";
  absl::StatusOr<WarehouseLayout> layout = ParseLayoutJson(json);
  ASSERT_TRUE(layout.ok()) << layout.status();
  ASSERT_EQ(layout->locations.size(), 1u);
  EXPECT_EQ(layout->locations[0].rack, "A01-R01");
  EXPECT_EQ(layout->locations[0].zone, "A01");
  ASSERT_EQ(layout->racks.size(), 1u);
  EXPECT_EQ(layout->racks[0].rack, "A01-R01");
  EXPECT_DOUBLE_EQ(layout->racks[0].footprint.size_m.x(), 10.8);
  EXPECT_FALSE(layout->has_floor);

  std::string floored = json;
  floored.insert(1, R"("floor": {"min_m": [0, 0], "max_m": [24.8, 17.8]}, )");
  absl::StatusOr<WarehouseLayout> with_floor = ParseLayoutJson(floored);
  ASSERT_TRUE(with_floor.ok()) << with_floor.status();
  EXPECT_TRUE(with_floor->has_floor);
  EXPECT_DOUBLE_EQ(with_floor->floor_max_m.x(), 24.8);
  EXPECT_DOUBLE_EQ(with_floor->floor_max_m.y(), 17.8);
  EXPECT_TRUE(with_floor->columns.empty());

  // The building's columns, when listed; a column that is no cuboid is named.
  std::string with_columns = json;
  with_columns.insert(1, R"("columns": [{"center_m": [12.4, 17.0, 4.0], "size_m": [0.5, 0.5, 8.0], "yaw_rad": 0}], )");
  absl::StatusOr<WarehouseLayout> columned = ParseLayoutJson(with_columns);
  ASSERT_TRUE(columned.ok()) << columned.status();
  ASSERT_EQ(columned->columns.size(), 1u);
  EXPECT_DOUBLE_EQ(columned->columns[0].center_m.x(), 12.4);
  EXPECT_DOUBLE_EQ(columned->columns[0].size_m.y(), 0.5);
  std::string bad_column = json;
  bad_column.insert(1, R"("columns": [{"center_m": [12.4, 17.0]}], )");
  EXPECT_THAT(ParseLayoutJson(bad_column).status().message(), HasSubstr("columns[0]"));
}

// As spreadsheets write them: a UTF-8 byte order mark, quoted fields, CRLF line ends.
TEST(WarehouseLayoutTest, ReadsCsvWithAByteOrderMarkAndQuotedFields) {
  absl::StatusOr<std::unordered_map<std::string, uint64_t>> counts = ParseExpectedCountsCsv(
      "\xEF\xBB\xBF\"location_code\",\"expected_count\"\r\n\"A-10-0-0\",20\r\nB-1,\"3\"\r\n");
  ASSERT_TRUE(counts.ok()) << counts.status();
  EXPECT_EQ(counts->at("A-10-0-0"), 20u);
  EXPECT_EQ(counts->at("B-1"), 3u);
  absl::StatusOr<WarehouseLayout> layout =
      ParseLayoutCsv("\xEF\xBB\xBFlocation_code,x,y,z,length,width,height,yaw\n\"A-01-1-0\",1,5,1,1,1,1,0\n");
  ASSERT_TRUE(layout.ok()) << layout.status();
  EXPECT_EQ(layout->locations.at(0).location_code, "A-01-1-0");
  // An open quote is named, as is a byte that is not UTF-8 (inside a location code).
  absl::StatusOr<std::unordered_map<std::string, uint64_t>> open_quote =
      ParseExpectedCountsCsv("location_code,expected_count\n\"A-1,2\n");
  EXPECT_THAT(open_quote.status().message(), HasSubstr("line 2: a quoted field is not closed"));
  absl::StatusOr<std::unordered_map<std::string, uint64_t>> latin1 =
      ParseExpectedCountsCsv("location_code,expected_count\nA-\xE9,2\n");
  EXPECT_THAT(latin1.status().message(), HasSubstr("line 2: location code"));
}

TEST(WarehouseLayoutTest, RejectsMalformedLayoutsNamingTheEntry) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "not valid JSON"},
      {R"({"locations": 3})", "'locations' array"},
      {R"({"locations": []})", "no locations"},
      {R"({"locations": [{"code": "A 1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}}]})", "locations[0]"},
      {R"({"locations": [{"code": "A-1", "cuboid": {"center": [0,0], "size": [1,1,1]}}]})", "locations[0] ('A-1')"},
      {R"({"locations": [{"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,-1,1]}}]})", "positive"},
      {R"({"locations": [{"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}},
                         {"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}}]})", "more than once"},
      {R"({"floor": {"min_m": [0, 0], "max_m": [0, 5]},
           "locations": [{"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}}]})", "'floor'"},
      {R"({"floor": {"min_m": [0, 0]},
           "locations": [{"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}}]})", "'floor'"},
  };
  for (const auto& [json, message] : cases) {
    absl::StatusOr<WarehouseLayout> layout = ParseLayoutJson(json);
    EXPECT_EQ(layout.status().code(), absl::StatusCode::kInvalidArgument) << json;
    EXPECT_THAT(layout.status().message(), HasSubstr(message)) << json;
  }
  EXPECT_THAT(ParseLayoutCsv("code,x\n").status().message(), HasSubstr("header"));
  EXPECT_THAT(ParseLayoutCsv("location_code,x,y,z,length,width,height,yaw\nA-1,1,2,3,1,1,x,0\n").status().message(),
              HasSubstr("line 2"));
  EXPECT_THAT(ParseLayoutCsv("location_code,x,y,z,length,width,height,yaw\nA-1,1,2,3\n").status().message(),
              HasSubstr("expected 8"));
}

TEST_F(InventoryStoreTest, ImportsCsvLayoutsAndRejectsAnotherWarehousesJson) {
  absl::StatusOr<size_t> imported = store_->ImportLayoutCsv(
      kWarehouse, "location_code,x,y,z,length,width,height,yaw\r\nC-01-1-1,1,1,1,2,2,2,0\r\nC-01-1-2,3,1,1,2,2,2,0\r\n");
  ASSERT_TRUE(imported.ok()) << imported.status();
  EXPECT_EQ(*imported, 2u);
  absl::StatusOr<WarehouseLayout> layout = store_->GetLayout(kWarehouse);
  ASSERT_TRUE(layout.ok());
  ASSERT_EQ(layout->locations.size(), 2u);
  EXPECT_EQ(layout->locations[1].location_code, "C-01-1-2");
  EXPECT_EQ(layout->locations[1].rack, "C-01");
  EXPECT_EQ(*store_->AssignLocationCode(kWarehouse, Eigen::Vector3d(3.5, 1, 1)), "C-01-1-2");
  const std::string other = R"({"warehouse": "w9", "locations": [
      {"code": "A-1", "cuboid": {"center": [0,0,0], "size": [1,1,1]}}]})";
  EXPECT_EQ(store_->ImportLayoutJson(kWarehouse, other).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->GetLayout(kWarehouse)->locations.size(), 2u) << "a refused import keeps the old layout";
}

TEST_F(InventoryStoreTest, DiscrepanciesCompareCountsWithImportedOrGivenExpectations) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  EXPECT_EQ(store_->GetDiscrepancies(session).status().code(), absl::StatusCode::kFailedPrecondition);
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1, 5, 1), 0.9), Item(2, Box(1.2, 5, 1), 0.9), Item(3, Box(3, 5, 1), 0.9),
                        Item(4, Box(1, 15, 1), 0.9)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  ASSERT_TRUE(store_
                  ->ImportExpectedCountsCsv(kWarehouse,
                                            "location_code,expected_count\nA-01-1-0,2\nA-01-1-1,3\nA-02-1-0,1\n")
                  .ok());
  absl::StatusOr<std::vector<Discrepancy>> discrepancies = store_->GetDiscrepancies(session);
  ASSERT_TRUE(discrepancies.ok()) << discrepancies.status();
  ASSERT_EQ(discrepancies->size(), 3u);
  EXPECT_EQ((*discrepancies)[0].location_code, "A-01-1-1");
  EXPECT_EQ((*discrepancies)[0].expected, 3u);
  EXPECT_EQ((*discrepancies)[0].counted, 1u);
  EXPECT_EQ((*discrepancies)[1].location_code, "A-02-1-0");
  EXPECT_EQ((*discrepancies)[1].counted, 0u);
  EXPECT_EQ((*discrepancies)[2].location_code, "B-01-1-0");
  EXPECT_EQ((*discrepancies)[2].expected, 0u);
  EXPECT_EQ((*discrepancies)[2].counted, 1u);

  // A session of zone A compares zone A only: the box counted in B is no discrepancy of it (until 2026-12-25
  // it was reported with an expected count of 0).
  ASSERT_TRUE(store_->EndSession(session).ok());
  const std::string zone_a = StartSession("A");
  ASSERT_TRUE(store_->ApplyFrameBatch(zone_a, batch).ok());
  absl::StatusOr<std::vector<Discrepancy>> in_zone = store_->GetDiscrepancies(zone_a);
  ASSERT_TRUE(in_zone.ok()) << in_zone.status();
  ASSERT_EQ(in_zone->size(), 2u);
  EXPECT_EQ((*in_zone)[0].location_code, "A-01-1-1");
  EXPECT_EQ((*in_zone)[1].location_code, "A-02-1-0");

  absl::StatusOr<std::vector<Discrepancy>> given =
      store_->GetDiscrepancies(zone_a, "location_code,expected_count\nA-01-1-0,2\nA-01-1-1,1\nB-01-1-0,1\n");
  ASSERT_TRUE(given.ok()) << given.status();
  EXPECT_TRUE(given->empty());
  for (const char* bad : {"code,count\nA,1\n", "location_code,expected_count\nA-1,-2\n",
                          "location_code,expected_count\nA-1,1\nA-1,2\n", "location_code,expected_count\nA-1\n"}) {
    EXPECT_EQ(store_->GetDiscrepancies(session, bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(store_->ImportExpectedCountsCsv(kWarehouse, bad).status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST_F(InventoryStoreTest, ExportsASessionAsCsvAndJson) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  FrameBatch batch;
  // 0.89996 must not come out as 0.9000, which passes a threshold of 0.9 that the stored one does not.
  batch.upsert_items = {Item(1, Box(1, 5, 1), 0.89996), Item(2, Box(3, 5, 1), 0.8)};
  UncertainAreaRecord area;
  area.area_id = -4;
  area.kind = UncertaintyKind::kPosition;
  area.cuboid = Box(9, 9, 1);
  batch.upsert_uncertain_areas = {area};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());

  absl::StatusOr<std::string> csv = store_->ExportSession(session, ExportFormat::kCsv);
  ASSERT_TRUE(csv.ok()) << csv.status();
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_TRUE(absl::StartsWith(lines[0], "kind,id,location_code,rack,zone,x,y,z"));
  EXPECT_TRUE(absl::StartsWith(lines[1], "item,1,A-01-1-0,A-01,A,1.0000,5.0000"));
  const std::vector<std::string> first = absl::StrSplit(lines[1], ',');
  ASSERT_GT(first.size(), 12u);
  EXPECT_EQ(first[12], "0.89996");
  EXPECT_TRUE(absl::StartsWith(lines[3], "uncertain_position,-4,"));

  absl::StatusOr<std::string> json_text = store_->ExportSession(session, ExportFormat::kJson);
  ASSERT_TRUE(json_text.ok()) << json_text.status();
  const nlohmann::json json = nlohmann::json::parse(*json_text);
  EXPECT_EQ(json["session"]["name"], session);
  EXPECT_EQ(json["session"]["counted_items"], 2);
  ASSERT_EQ(json["items"].size(), 2u);
  EXPECT_EQ(json["items"][1]["location_code"], "A-01-1-1");
  EXPECT_EQ(json["uncertain_areas"][0]["kind"], "POSITION");
  EXPECT_EQ(store_->ExportSession(session, static_cast<ExportFormat>(0)).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// ---- Durability and concurrency ----

TEST_F(InventoryStoreTest, ReopeningResumesTheOpenSession) {
  const std::string session = StartSession("A");
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1, 5, 1), 0.9)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  store_.reset();
  absl::StatusOr<std::unique_ptr<InventoryStore>> reopened = InventoryStore::Open(path_);
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  absl::StatusOr<std::vector<SessionRecord>> open = (*reopened)->ListOpenSessions();
  ASSERT_TRUE(open.ok());
  ASSERT_EQ(open->size(), 1u);
  EXPECT_EQ((*open)[0].name, session);
  EXPECT_EQ((*open)[0].counted_items, 1u);
  batch.upsert_items = {Item(2, Box(3, 5, 1), 0.9)};
  EXPECT_TRUE((*reopened)->ApplyFrameBatch(session, batch).ok());
}

TEST_F(InventoryStoreTest, TheNextIdsOutliveTheDeletedItemsAndAreasAndAReopening) {
  const std::string session = StartSession("A");
  EXPECT_EQ(store_->GetSession(session)->next_item_id, 1);
  FrameBatch batch;
  batch.upsert_items = {Item(1, Box(1, 5, 1), 0.9), Item(6, Box(3, 5, 1), 0.9)};
  UncertainAreaRecord area;
  area.area_id = -3;
  batch.upsert_uncertain_areas = {area};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  FrameBatch removal;
  removal.delete_item_ids = {6};
  removal.delete_uncertain_area_ids = {-3};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, removal).ok());
  absl::StatusOr<SessionRecord> record = store_->GetSession(session);
  ASSERT_TRUE(record.ok()) << record.status();
  EXPECT_EQ(record->counted_items, 1u);
  EXPECT_EQ(record->next_item_id, 7);
  EXPECT_EQ(record->next_area_id, 4);
  // A later batch with smaller ids does not move them back.
  FrameBatch update;
  update.upsert_items = {Item(1, Box(1, 5, 1), 0.8)};
  ASSERT_TRUE(store_->ApplyFrameBatch(session, update).ok());

  store_.reset();
  absl::StatusOr<std::unique_ptr<InventoryStore>> reopened = InventoryStore::Open(path_);
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  record = (*reopened)->GetSession(session);
  ASSERT_TRUE(record.ok()) << record.status();
  EXPECT_EQ(record->next_item_id, 7);
  EXPECT_EQ(record->next_area_id, 4);

  FrameBatch huge;
  huge.upsert_items = {Item(int64_t{1} << 62, Box(1, 5, 1), 0.9)};
  EXPECT_TRUE((*reopened)->ApplyFrameBatch(session, huge).ok());
  huge.upsert_items = {Item((int64_t{1} << 62) + 1, Box(1, 5, 1), 0.9)};
  absl::Status refused = (*reopened)->ApplyFrameBatch(session, huge);
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.message(), HasSubstr("2^62"));
  FrameBatch lowest;
  lowest.delete_uncertain_area_ids = {std::numeric_limits<int64_t>::min()};
  EXPECT_EQ((*reopened)->ApplyFrameBatch(session, lowest).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*reopened)->GetSession(session)->next_item_id, (int64_t{1} << 62) + 1);
}

constexpr int kItemsPerKillBatch = 10;

// The child of the SIGKILL test: writes batches forever, reporting each committed batch number on `fd`.
[[noreturn]] void WriteBatchesUntilKilled(const std::string& path, const std::string& session, int fd) {
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path);
  if (!store.ok()) _exit(3);
  for (int32_t batch_number = 0;; ++batch_number) {
    FrameBatch batch;
    for (int i = 0; i < kItemsPerKillBatch; ++i) {
      batch.upsert_items.push_back(
          Item(static_cast<int64_t>(batch_number) * kItemsPerKillBatch + i, Box(1 + 0.01 * i, 5, 1), 0.9));
    }
    UncertainAreaRecord area;
    area.area_id = -(batch_number + 1);
    batch.upsert_uncertain_areas = {area};
    if (batch_number > 0) batch.delete_uncertain_area_ids = {-batch_number};
    batch.poses = {PoseSample{"agv-1", absl::FromUnixMillis(batch_number), Pose2{0.1 * batch_number, 0, 0}}};
    if (!(*store)->ApplyFrameBatch(session, batch).ok()) _exit(4);
    if (write(fd, &batch_number, sizeof(batch_number)) != sizeof(batch_number)) _exit(5);
  }
}

TEST_F(InventoryStoreTest, ASigkilledWriterLosesAtMostTheBatchInFlight) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  store_.reset();  // the child opens its own store; nothing is shared across fork()

  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipe_fds[0]);
    WriteBatchesUntilKilled(path_, session, pipe_fds[1]);
  }
  close(pipe_fds[1]);
  constexpr int kBatchesBeforeKill = 60;
  int32_t last_reported = -1;
  for (int i = 0; i < kBatchesBeforeKill; ++i) {
    int32_t number = -1;
    ASSERT_EQ(read(pipe_fds[0], &number, sizeof(number)), static_cast<ssize_t>(sizeof(number)));
    ASSERT_EQ(number, last_reported + 1);
    last_reported = number;
  }
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int wait_status = 0;
  ASSERT_EQ(waitpid(child, &wait_status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(wait_status) && WTERMSIG(wait_status) == SIGKILL);
  int32_t number = -1;
  while (read(pipe_fds[0], &number, sizeof(number)) == static_cast<ssize_t>(sizeof(number))) last_reported = number;
  close(pipe_fds[0]);

  absl::StatusOr<std::unique_ptr<InventoryStore>> reopened = InventoryStore::Open(path_);
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  EXPECT_EQ(RawQueryInt(path_, "SELECT COUNT(*) FROM pragma_integrity_check WHERE integrity_check = 'ok'"), 1);
  absl::StatusOr<SessionRecord> resumed = (*reopened)->GetSession(session);
  ASSERT_TRUE(resumed.ok());
  EXPECT_EQ(resumed->state, SessionState::kOpen);
  // Every reported batch is there; at most one more (committed but killed before reporting); all complete.
  const uint64_t items = resumed->counted_items;
  ASSERT_EQ(items % kItemsPerKillBatch, 0u) << "a torn batch";
  const int64_t batches = static_cast<int64_t>(items / kItemsPerKillBatch);
  EXPECT_GE(batches, last_reported + 1);
  EXPECT_LE(batches, last_reported + 2);
  EXPECT_EQ((*reopened)->CountItems(session, GroupBy::kLocation, "location=A-01-1-0")->total, items);
  EXPECT_EQ(resumed->uncertain_areas, 1u);
  absl::StatusOr<Page<UncertainAreaRecord>> areas = (*reopened)->ListUncertainAreas(session, 10, "");
  ASSERT_EQ(areas->entries.size(), 1u);
  EXPECT_EQ(areas->entries[0].area_id, -batches);
  EXPECT_EQ((*reopened)->GetTrajectories(session)->size(), static_cast<size_t>(batches));
  absl::StatusOr<Page<ItemRecord>> last = (*reopened)->ListItems(session, "", 1000, "");
  ASSERT_TRUE(last.ok());
  EXPECT_EQ(last->entries.back().object_id, batches * kItemsPerKillBatch - 1);
}

// Waits until `queries` has grown by `more` (or 10 s have passed), so that readers run between two writes.
void WaitForQueries(const std::atomic<int>& queries, int more) {
  const int target = queries.load() + more;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (queries.load() < target && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
}

// An ended session is deleted with every row stored for it, in every table; another session's rows stay. An
// open session is refused (end it first), an unknown one is NOT_FOUND.
TEST_F(InventoryStoreTest, DeletesAnEndedSessionWithEverythingStoredForIt) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string doomed = StartSession();
  const auto fill = [this](const std::string& session) {
    FrameBatch batch;
    for (int i = 0; i < 3; ++i) batch.upsert_items.push_back(Item(i + 1, Box(1 + 2 * i, 5, 1), 0.9));
    UncertainAreaRecord area;
    area.area_id = -1;
    area.cuboid = Box(3, 9, 1);
    area.confidence = 0.4;
    area.vehicle_id = "agv-1";
    area.last_seen = absl::FromUnixSeconds(1000);
    batch.upsert_uncertain_areas.push_back(area);
    batch.object_points.push_back(ObjectPoints{1, 0.05, {Eigen::Vector3f(1, 5, 1), Eigen::Vector3f(1, 5, 1.1f)}});
    batch.poses.push_back(PoseSample{"agv-1", absl::FromUnixSeconds(1000), Pose2{1.0, 2.0, 0.0}});
    ASSERT_TRUE(store_->ApplyFrameBatch(session, batch).ok());
  };
  fill(doomed);
  const absl::Status open_refused = store_->DeleteSession(doomed);
  EXPECT_EQ(open_refused.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(open_refused.message(), HasSubstr("end it before deleting it"));
  ASSERT_TRUE(store_->EndSession(doomed).ok());
  const std::string kept = StartSession();
  fill(kept);
  const std::string doomed_id = doomed.substr(doomed.rfind('/') + 1);
  const int64_t doomed_key =
      RawQueryInt(path_, absl::StrCat("SELECT session_key FROM sessions WHERE session_id = '", doomed_id, "'"));
  ASSERT_GT(doomed_key, 0);
  const std::vector<std::string> session_tables = {
      "session_vehicles", "items", "uncertain_areas", "object_points", "pose_samples", "zone_counts",
      "rack_counts", "location_counts", "zone_band_counts", "rack_band_counts"};
  for (const std::string& table : session_tables) {
    EXPECT_GT(RawQueryInt(path_, absl::StrCat("SELECT COUNT(*) FROM ", table, " WHERE session_key = ", doomed_key)), 0)
        << table << " has no row to delete: the test shows nothing for it";
  }
  ASSERT_TRUE(store_->DeleteSession(doomed).ok());
  EXPECT_EQ(store_->GetSession(doomed).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->DeleteSession(doomed).code(), absl::StatusCode::kNotFound);
  for (const std::string& table : session_tables) {
    EXPECT_EQ(RawQueryInt(path_, absl::StrCat("SELECT COUNT(*) FROM ", table, " WHERE session_key = ", doomed_key)), 0)
        << table;
  }
  EXPECT_EQ(store_->CountItems(kept, GroupBy::kNone, "")->total, 3u);
  EXPECT_EQ(store_->ListUncertainAreas(kept, 10, "")->entries.size(), 1u);
  EXPECT_EQ(store_->GetTrajectories(kept)->size(), 1u);
  EXPECT_EQ(store_->DeleteSession("warehouses/w1/sessions/nope").code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store_->DeleteSession("not a name").code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(InventoryStoreTest, ReadersSeeWholeBatchesWhileTheWriterWrites) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  std::atomic<bool> done{false};
  std::atomic<int> torn{0};
  std::atomic<int> queries{0};
  std::atomic<int> between_batches{0};  // counts that saw some batches and not yet all
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&] {
      while (!done.load()) {
        absl::StatusOr<CountResult> counts = store_->CountItems(session, GroupBy::kZone, "");
        if (!counts.ok() || counts->total % 4 != 0) ++torn;
        if (counts.ok() && counts->total > 0 && counts->total < 200) ++between_batches;
        ++queries;
      }
    });
  }
  bool written = true;
  for (int b = 0; b < 50 && written; ++b) {
    FrameBatch batch;
    for (int i = 0; i < 4; ++i) batch.upsert_items.push_back(Item(b * 4 + i, Box(1 + 2 * (i % 3), 5 + 10 * (i % 2), 1), 0.9));
    written = store_->ApplyFrameBatch(session, batch).ok();
    WaitForQueries(queries, 3);  // the readers count between every two batches
  }
  done = true;
  for (std::thread& reader : readers) reader.join();
  ASSERT_TRUE(written);
  EXPECT_EQ(torn.load(), 0);
  EXPECT_GT(between_batches.load(), 0) << "no count was taken while the batches were being written";
  EXPECT_EQ(store_->CountItems(session, GroupBy::kNone, "")->total, 200u);
}

// A count with min_confidence adds two parts read by two statements: the bands above the threshold's and the
// threshold's own band. Items that the writer keeps moving between the two must be counted once each.
TEST_F(InventoryStoreTest, ConfidenceCountsSeeOneSnapshotWhileItemsChangeBand) {
  ASSERT_TRUE(store_->ImportLayout(kWarehouse, TestLayout()).ok());
  const std::string session = StartSession();
  constexpr int kItems = 20;
  // The threshold 0.902 lies inside band 90, so a count reads the band counts and the band's items (0.9, on a
  // band edge, would read the band counts only).
  constexpr double kOwnBandConfidence = 0.905;     // band 90, the threshold's own band
  constexpr double kHigherBandConfidence = 0.955;  // band 95
  const auto write_all = [&](double confidence) {
    FrameBatch batch;
    for (int i = 0; i < kItems; ++i) batch.upsert_items.push_back(Item(i + 1, Box(1 + 2 * (i % 3), 5, 1), confidence));
    return store_->ApplyFrameBatch(session, batch);
  };
  ASSERT_TRUE(write_all(kOwnBandConfidence).ok());
  std::atomic<bool> done{false};
  std::atomic<int> wrong{0};
  std::atomic<int> queries{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r) {
    readers.emplace_back([&] {
      while (!done.load()) {
        absl::StatusOr<CountResult> counts = store_->CountItems(session, GroupBy::kZone, "min_confidence=0.902");
        if (!counts.ok() || counts->total != kItems) ++wrong;
        ++queries;
      }
    });
  }
  bool written = true;
  for (int b = 0; b < 200 && written; ++b) {
    written = write_all(b % 2 == 0 ? kHigherBandConfidence : kOwnBandConfidence).ok();
    WaitForQueries(queries, 3);  // the readers count between every two writes
  }
  done = true;
  for (std::thread& reader : readers) reader.join();
  ASSERT_TRUE(written);
  EXPECT_EQ(wrong.load(), 0) << "of " << queries.load() << " counts";
  EXPECT_GE(queries.load(), 200 * 3);
}

// Many more callers than reader connections, in both pools: each is served in turn (a lost hand-over would
// hang the test), and every answer is one the writer committed.
TEST(InventoryStoreReadersTest, CallersQueueForTheConnectionsAndAllAreServed) {
  InventoryStoreOptions options;
  options.reader_connections = 1;
  options.bulk_reader_connections = 1;
  absl::StatusOr<std::unique_ptr<InventoryStore>> opened = InventoryStore::Open(MakeTempDir() + "/q.db", options);
  ASSERT_TRUE(opened.ok()) << opened.status();
  InventoryStore& store = **opened;
  absl::StatusOr<SessionRecord> session = store.StartSession(kWarehouse, "", {"agv-1"});
  ASSERT_TRUE(session.ok()) << session.status();
  constexpr int kCallers = 12;
  constexpr int kCallsEach = 300;
  constexpr int kBatches = 50;
  constexpr int kItemsPerBatch = 2;
  std::atomic<int> failed{0};
  std::atomic<int> served{0};
  std::vector<std::thread> callers;
  for (int c = 0; c < kCallers; ++c) {
    callers.emplace_back([&] {
      for (int q = 0; q < kCallsEach; ++q) {
        absl::StatusOr<CountResult> counts = store.CountItems(session->name, GroupBy::kNone, "");
        // Batches add whole pairs of items, so a committed count is even.
        if (!counts.ok() || counts->total % kItemsPerBatch != 0) ++failed;
        ++served;
      }
    });
  }
  constexpr int kExporters = 3;
  constexpr int kExportsEach = 20;
  std::atomic<int> exported{0};
  for (int e = 0; e < kExporters; ++e) {
    callers.emplace_back([&] {
      for (int x = 0; x < kExportsEach; ++x) {
        if (!store.ExportSession(session->name, ExportFormat::kJson).ok()) ++failed;
        ++exported;
      }
    });
  }
  bool written = true;  // no ASSERT before the callers are joined
  for (int b = 0; b < kBatches && written; ++b) {
    FrameBatch batch;
    for (int i = 0; i < kItemsPerBatch; ++i) {
      const int64_t id = b * kItemsPerBatch + i + 1;
      batch.upsert_items.push_back(Item(id, Box(static_cast<double>(id), 5, 1), 0.9));
    }
    written = store.ApplyFrameBatch(session->name, batch).ok();
  }
  for (std::thread& caller : callers) caller.join();
  ASSERT_TRUE(written);
  EXPECT_EQ(failed.load(), 0);
  EXPECT_EQ(served.load(), kCallers * kCallsEach);
  EXPECT_EQ(exported.load(), kExporters * kExportsEach);
  EXPECT_EQ(store.CountItems(session->name, GroupBy::kNone, "")->total,
            static_cast<uint64_t>(kBatches * kItemsPerBatch));
}

// ---- Request syntax ----

TEST(RequestSyntaxTest, PrefixUpperBoundIsTheNextStringAfterThePrefixRange) {
  EXPECT_EQ(PrefixUpperBound("A-0"), "A-1");
  EXPECT_EQ(PrefixUpperBound(""), "");
  EXPECT_EQ(PrefixUpperBound(std::string("a\xff", 2)), "b");
}

TEST(RequestSyntaxTest, ParsesEveryFilterKey) {
  absl::StatusOr<ItemFilter> filter = ParseItemFilter("zone=A AND rack=A-0* AND location=A-01-2-3 AND min_confidence=0.5");
  ASSERT_TRUE(filter.ok()) << filter.status();
  EXPECT_EQ(filter->zone->value, "A");
  EXPECT_FALSE(filter->zone->prefix);
  EXPECT_EQ(filter->rack->value, "A-0");
  EXPECT_TRUE(filter->rack->prefix);
  EXPECT_EQ(filter->location->value, "A-01-2-3");
  EXPECT_DOUBLE_EQ(*filter->min_confidence, 0.5);
  EXPECT_FALSE(ParseItemFilter("")->zone.has_value());
}

}  // namespace
}  // namespace rackscan::inventory
