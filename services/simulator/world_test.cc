#include "services/simulator/world.h"

#include <set>
#include <string>

#include "gtest/gtest.h"
#include "services/simulator/route_path.h"

namespace rackscan::sim {
namespace {

// True when the footprints (2D, yaw ignored for these axis-aligned structures) of a and b overlap.
bool FootprintsOverlap(const Cuboid& a, const Cuboid& b, double margin_m) {
  return std::abs(a.center_m.x() - b.center_m.x()) < 0.5 * (a.size_m.x() + b.size_m.x()) + margin_m &&
         std::abs(a.center_m.y() - b.center_m.y()) < 0.5 * (a.size_m.y() + b.size_m.y()) + margin_m;
}

TEST(WorldTest, SameSeedGivesTheSameWarehouse) {
  auto a = GenerateWarehouse(7, WarehousePreset::kSmall);
  auto b = GenerateWarehouse(7, WarehousePreset::kSmall);
  auto c = GenerateWarehouse(8, WarehousePreset::kSmall);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(GroundTruthToJson(*a).dump(), GroundTruthToJson(*b).dump());
  EXPECT_EQ(LayoutToJson(*a).dump(), LayoutToJson(*b).dump());
  EXPECT_NE(GroundTruthToJson(*a).dump(), GroundTruthToJson(*c).dump());
}

TEST(WorldTest, LocationCodesAreUniqueAndCoverEveryBayAndLevel) {
  auto w = GenerateWarehouse(3, WarehousePreset::kMedium);
  ASSERT_TRUE(w.ok());
  std::set<std::string> codes;
  for (const RackLocation& l : w->locations) codes.insert(l.location_code);
  const WarehouseOptions& o = w->options;
  EXPECT_EQ(codes.size(), w->locations.size());
  EXPECT_EQ(codes.size(), static_cast<size_t>(o.rack_rows * o.bays_per_row * o.levels));
  EXPECT_TRUE(codes.count("A01-R01-L1-B01"));
  for (const BoxTruth& box : w->boxes) EXPECT_TRUE(codes.count(box.location_code)) << box.location_code;
}

TEST(WorldTest, BoxesLieInsideTheirLocationWithUniqueIds) {
  auto w = GenerateWarehouse(11, WarehousePreset::kMedium);
  ASSERT_TRUE(w.ok());
  std::map<std::string, Cuboid> volumes;
  for (const RackLocation& l : w->locations) volumes[l.location_code] = l.volume;
  std::set<int32_t> ids;
  for (const BoxTruth& box : w->boxes) {
    ids.insert(box.id);
    const Cuboid& v = volumes.at(box.location_code);
    // The box centre is inside the location; its top stays below the location's ceiling.
    EXPECT_LE(std::abs(box.cuboid.center_m.x() - v.center_m.x()), 0.5 * v.size_m.x()) << box.id;
    EXPECT_LE(std::abs(box.cuboid.center_m.y() - v.center_m.y()), 0.5 * v.size_m.y()) << box.id;
    EXPECT_LE(box.cuboid.center_m.z() + 0.5 * box.cuboid.size_m.z(), v.center_m.z() + 0.5 * v.size_m.z() + 1e-9)
        << box.id;
    EXPECT_GT(box.cuboid.center_m.z() - 0.5 * box.cuboid.size_m.z(), v.center_m.z() - 0.5 * v.size_m.z());
  }
  EXPECT_EQ(ids.size(), w->boxes.size());
}

TEST(WorldTest, PresetsHaveTheAdvertisedScale) {
  auto small = GenerateWarehouse(1, WarehousePreset::kSmall);
  auto medium = GenerateWarehouse(1, WarehousePreset::kMedium);
  auto large = GenerateWarehouse(1, WarehousePreset::kLarge);
  ASSERT_TRUE(small.ok() && medium.ok() && large.ok());
  EXPECT_EQ(small->racks.size(), 2u);
  EXPECT_GE(medium->boxes.size(), 200u);
  EXPECT_LE(medium->boxes.size(), 450u);
  EXPECT_GT(large->boxes.size(), medium->boxes.size());
  // Some slots are empty: fewer pallets on a level than slots overall.
  EXPECT_LT(medium->boxes.size(), static_cast<size_t>(5 * 6 * 4 * 3 * 3));
}

TEST(WorldTest, SweepRouteKeepsClearOfRacks) {
  auto w = GenerateWarehouse(5, WarehousePreset::kMedium);
  ASSERT_TRUE(w.ok());
  auto path = RoutePath::Create(w->sweep_route, true, w->route_corner_radius_m);
  ASSERT_TRUE(path.ok()) << path.status();
  for (double s = 0.0; s < path->length_m(); s += 0.25) {
    const Eigen::Vector2d p = path->PointAt(s);
    Cuboid probe;
    probe.center_m = Eigen::Vector3d(p.x(), p.y(), 1.0);
    probe.size_m = Eigen::Vector3d(0.0, 0.0, 1.0);
    for (const RackRow& rack : w->racks) {
      EXPECT_FALSE(FootprintsOverlap(probe, rack.footprint, 1.0)) << "route point " << p.transpose();
    }
  }
}

TEST(WorldTest, LayoutJsonListsEveryLocation) {
  auto w = GenerateWarehouse(2, WarehousePreset::kSmall);
  ASSERT_TRUE(w.ok());
  const nlohmann::json layout = LayoutToJson(*w);
  EXPECT_EQ(layout["locations"].size(), w->locations.size());
  EXPECT_EQ(layout["racks"].size(), 2u);
  EXPECT_EQ(layout["locations"][0]["volume"]["size_m"].size(), 3u);
  // The small preset's one building column, as the static map lists it.
  ASSERT_EQ(layout["columns"].size(), 1u);
  EXPECT_EQ(layout["columns"][0]["center_m"][1].get<double>(), w->columns[0].center_m.y());
  const nlohmann::json truth = GroundTruthToJson(*w);
  EXPECT_EQ(truth["boxes"].size(), w->boxes.size());
}

TEST(WorldTest, RejectsImpossibleOptions) {
  WarehouseOptions o = OptionsForPreset(WarehousePreset::kSmall);
  o.rack_rows = 0;
  EXPECT_EQ(GenerateWarehouse(1, o).status().code(), absl::StatusCode::kInvalidArgument);
  o = OptionsForPreset(WarehousePreset::kSmall);
  o.level_pitch_m = 0.3;
  EXPECT_EQ(GenerateWarehouse(1, o).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(ParseWarehousePreset("huge").ok());
  EXPECT_EQ(*ParseWarehousePreset("medium"), WarehousePreset::kMedium);
}

}  // namespace
}  // namespace rackscan::sim
