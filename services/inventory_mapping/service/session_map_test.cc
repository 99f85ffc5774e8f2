#include "services/inventory_mapping/service/session_map.h"

#include <stdlib.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace rackscan::inventory {
namespace {

Cuboid BoxAt(double x, double y) {
  Cuboid cuboid;
  cuboid.center_m = Eigen::Vector3d(x, y, 0.5);
  cuboid.size_m = Eigen::Vector3d(0.5, 0.5, 0.4);
  return cuboid;
}

// A resumed session gets back its counted items with their points and its uncertain areas under their ids,
// so that the map creator goes on numbering after them.
TEST(SessionMapTest, LoadsItemsWithPointsAndUncertainAreasUnderTheirIds) {
  std::string dir = ::testing::TempDir() + "/session_map_test_XXXXXX";
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  {
    absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(dir + "/inventory.db");
    ASSERT_TRUE(store.ok()) << store.status();
    absl::StatusOr<SessionRecord> session = (*store)->StartSession("warehouses/w", "", {"agv-1"});
    ASSERT_TRUE(session.ok()) << session.status();
    FrameBatch batch;
    for (int64_t id : {1, 2}) {
      ItemRecord item;
      item.object_id = id;
      item.cuboid = BoxAt(static_cast<double>(id), 0.0);
      item.confidence = 0.9;
      item.observations = 4;
      item.vehicle_id = "agv-1";
      batch.upsert_items.push_back(item);
    }
    batch.object_points.push_back(ObjectPoints{1, 0.05, {Eigen::Vector3f(1.0F, 0.0F, 0.5F)}});
    for (int64_t id : {-1, -2, -3}) {
      UncertainAreaRecord area;
      area.area_id = id;
      area.cuboid = BoxAt(0.0, static_cast<double>(-id));
      area.kind = id == -2 ? UncertaintyKind::kPosition : UncertaintyKind::kDetection;
      area.confidence = 0.4;
      area.vehicle_id = "agv-1";
      batch.upsert_uncertain_areas.push_back(area);
    }
    ASSERT_TRUE((*store)->ApplyFrameBatch(session->name, batch).ok());

    absl::StatusOr<std::vector<mapping::MapObject>> objects = LoadSessionMap(**store, session->name);
    ASSERT_TRUE(objects.ok()) << objects.status();
    ASSERT_EQ(objects->size(), 5u);
    EXPECT_EQ((*objects)[0].id, 1);
    EXPECT_EQ((*objects)[0].points_world.size(), 1u);
    EXPECT_EQ((*objects)[0].observations, 4);
    int uncertain = 0;
    for (const mapping::MapObject& object : *objects) {
      if (object.id > 0) continue;
      ++uncertain;
      const mapping::UncertaintyKind expected =
          object.id == -2 ? mapping::UncertaintyKind::kPosition : mapping::UncertaintyKind::kDetection;
      EXPECT_EQ(object.kind, expected);
      EXPECT_NEAR(object.cuboid.center_m.y(), static_cast<double>(-object.id), 1e-9);
    }
    EXPECT_EQ(uncertain, 3);

    absl::StatusOr<std::unique_ptr<mapping::MapCreator>> map =
        mapping::MapCreator::Create(mapping::MapCreatorOptions{});
    ASSERT_TRUE(map.ok()) << map.status();
    ASSERT_TRUE((*map)->Restore(*std::move(objects)).ok());
    EXPECT_EQ((*map)->certain_count(), 2);
    EXPECT_EQ((*map)->uncertain_count(), 3);

    EXPECT_EQ(LoadSessionMap(**store, "warehouses/w/sessions/nope").status().code(), absl::StatusCode::kNotFound);

    // More areas than one page holds (1000) all come back.
    FrameBatch many;
    for (int64_t id = 4; id <= 1205; ++id) {
      UncertainAreaRecord area;
      area.area_id = -id;
      area.cuboid = BoxAt(0.0, static_cast<double>(id));
      many.upsert_uncertain_areas.push_back(area);
    }
    ASSERT_TRUE((*store)->ApplyFrameBatch(session->name, many).ok());
    absl::StatusOr<std::vector<UncertainAreaRecord>> all = ListAllUncertainAreas(**store, session->name);
    ASSERT_TRUE(all.ok()) << all.status();
    EXPECT_EQ(all->size(), 1205u);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rackscan::inventory
