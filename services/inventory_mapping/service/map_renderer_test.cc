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

// A pose from a localisation glitch (sensing admits up to 1e7 m) is left out of the frame the warehouse sets,
// so the session's map still renders at its usual size (until 2026-12-25 every render of it failed).
TEST(MapRendererTest, APoseFarOutsideTheWarehouseDoesNotWidenTheMap) {
  const absl::StatusOr<std::string> usual = RenderMapPng(OneBoxAndATrajectory(), 20.0);
  ASSERT_TRUE(usual.ok()) << usual.status();
  MapRenderInput input = OneBoxAndATrajectory();
  input.poses[1].pose.x_m = 9e6;
  const absl::StatusOr<std::string> png = RenderMapPng(input, 20.0);
  ASSERT_TRUE(png.ok()) << png.status();
  // Same size: the PNG header's width and height (bytes 16..23) are those of the usual map.
  EXPECT_EQ(png->substr(16, 8), usual->substr(16, 8));
}

// With nothing but trajectories, a pose a million kilometres away makes a map too large to draw: a clear
// error, not an int overflow.
TEST(MapRendererTest, ATrajectoryAloneTooLargeToDrawIsAClearError) {
  MapRenderInput input = OneBoxAndATrajectory();
  input.items.clear();
  input.poses[1].pose.x_m = 1e9;
  const absl::StatusOr<std::string> png = RenderMapPng(input, 20.0);
  EXPECT_EQ(png.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(png.status().message(), HasSubstr("far outside the warehouse"));
}

}  // namespace
}  // namespace rackscan::inventory
