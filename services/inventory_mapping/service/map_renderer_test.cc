#include "services/inventory_mapping/service/map_renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan::inventory {
namespace {

using ::testing::HasSubstr;

MapRenderInput OneBoxAndATrajectory() {
  MapRenderInput input;
  ItemRecord item;
  item.object_id = 1;
  item.cuboid.center_m = Eigen::Vector3d(2.0, 3.0, 0.5);
  item.cuboid.size_m = Eigen::Vector3d(0.5, 0.5, 0.4);
  input.items.push_back(item);
  for (double x : {0.0, 1.0, 2.0}) {
    PoseSample pose;
    pose.vehicle_id = "agv-1";
    pose.pose.x_m = x;
    input.poses.push_back(pose);
  }
  return input;
}

TEST(MapRendererTest, DrawsAPng) {
  absl::StatusOr<std::string> png = RenderMapPng(OneBoxAndATrajectory(), 20.0);
  ASSERT_TRUE(png.ok()) << png.status();
  ASSERT_GT(png->size(), 8u);
  EXPECT_EQ(png->substr(1, 3), "PNG");
}

// A stored pose a million kilometres away makes a map too large to draw: a clear error, not an int overflow.
TEST(MapRendererTest, APoseFarOutsideTheWarehouseIsAClearError) {
  MapRenderInput input = OneBoxAndATrajectory();
  input.poses[1].pose.x_m = 1e9;
  const absl::StatusOr<std::string> png = RenderMapPng(input, 20.0);
  EXPECT_EQ(png.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(png.status().message(), HasSubstr("far outside the warehouse"));
}

}  // namespace
}  // namespace rackscan::inventory
