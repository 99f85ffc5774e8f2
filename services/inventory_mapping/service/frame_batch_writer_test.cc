#include "services/inventory_mapping/service/frame_batch_writer.h"

#include <sqlite3.h>
#include <stdlib.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace rackscan::inventory {
namespace {

ItemRecord Item(int64_t id) {
  ItemRecord item;
  item.object_id = id;
  item.cuboid.center_m = Eigen::Vector3d(static_cast<double>(id), 0.0, 0.5);
  item.cuboid.size_m = Eigen::Vector3d(0.5, 0.5, 0.4);
  item.confidence = 0.9;
  item.observations = 1;
  item.vehicle_id = "agv-1";
  return item;
}

// Another process holds the database's write lock while a frame merges two boxes: the store refuses that
// batch. Once the lock is released, the next write brings the store level with the map again.
TEST(FrameBatchWriterTest, ABatchRefusedWhileAnotherProcessHoldsTheLockIsWrittenBeforeTheNext) {
  std::string dir = ::testing::TempDir() + "/frame_batch_writer_test_XXXXXX";
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  const std::string path = dir + "/inventory.db";
  {
    InventoryStoreOptions options;
    options.busy_timeout = absl::Milliseconds(50);
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path, options);
    ASSERT_TRUE(store.ok()) << store.status();
    absl::StatusOr<SessionRecord> session = (*store)->StartSession("warehouses/w", "", {"agv-1"});
    ASSERT_TRUE(session.ok()) << session.status();
    FrameBatchWriter writer(store->get(), session->name, 100);
    FrameBatch first;
    first.upsert_items = {Item(1), Item(2)};
    ASSERT_TRUE(writer.Write(first).ok());

    sqlite3* other = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
    FrameBatch merge;  // object 2 was merged into object 1
    merge.upsert_items = {Item(1)};
    merge.upsert_items[0].observations = 2;
    merge.delete_item_ids = {2};
    EXPECT_TRUE(absl::IsUnavailable(writer.Write(merge)));
    EXPECT_EQ(writer.pending(), 1u);
    ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(other);

    FrameBatch next;
    next.upsert_items = {Item(3)};
    ASSERT_TRUE(writer.Write(next).ok());
    EXPECT_EQ(writer.pending(), 0u);
    EXPECT_EQ(writer.dropped(), 0u);
    absl::StatusOr<CountResult> count = (*store)->CountItems(session->name, GroupBy::kNone, "");
    ASSERT_TRUE(count.ok()) << count.status();
    EXPECT_EQ(count->total, 2u);  // objects 1 and 3; without the kept batch, 1, 2 and 3
    absl::StatusOr<Page<ItemRecord>> items = (*store)->ListItems(session->name, "", 10, "");
    ASSERT_TRUE(items.ok());
    ASSERT_EQ(items->entries.size(), 2u);
    EXPECT_EQ(items->entries[0].observations, 2u);

    // A batch the store finds invalid is not kept (it would block every later one).
    FrameBatch invalid;
    invalid.upsert_items = {Item(4)};
    invalid.upsert_items[0].cuboid.center_m.x() = std::nan("");
    EXPECT_FALSE(writer.Write(invalid).ok());
    EXPECT_EQ(writer.pending(), 0u);
    EXPECT_EQ(writer.dropped(), 1u);
  }
  std::filesystem::remove_all(dir);
}

// While the store keeps refusing, at most max_pending batches are kept; the oldest go first.
TEST(FrameBatchWriterTest, KeepsAtMostMaxPendingBatches) {
  std::string dir = ::testing::TempDir() + "/frame_batch_writer_test_XXXXXX";
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  const std::string path = dir + "/inventory.db";
  {
    InventoryStoreOptions options;
    options.busy_timeout = absl::Milliseconds(10);
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(path, options);
    ASSERT_TRUE(store.ok()) << store.status();
    absl::StatusOr<SessionRecord> session = (*store)->StartSession("warehouses/w", "", {"agv-1"});
    ASSERT_TRUE(session.ok());
    FrameBatchWriter writer(store->get(), session->name, 3);
    sqlite3* other = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
    for (int64_t id = 1; id <= 5; ++id) {
      FrameBatch batch;
      batch.upsert_items = {Item(id)};
      EXPECT_FALSE(writer.Write(batch).ok());
    }
    EXPECT_EQ(writer.pending(), 3u);
    EXPECT_EQ(writer.dropped(), 2u);
    ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(other);
    ASSERT_TRUE(writer.Flush().ok());
    EXPECT_EQ(writer.pending(), 0u);
    absl::StatusOr<Page<ItemRecord>> items = (*store)->ListItems(session->name, "", 10, "");
    ASSERT_TRUE(items.ok());
    ASSERT_EQ(items->entries.size(), 3u);
    EXPECT_EQ(items->entries[0].object_id, 3);  // 1 and 2 were dropped
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rackscan::inventory
