#include "services/navigation/obstacle_memory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "services/navigation/vehicle_controller.h"

namespace rackscan::navigation {
namespace {

// Points on the faces of an upright box standing at world (x, y) with the given half sizes, seen from nowhere in
// particular: enough for the memory, which only needs the cells and their heights.
std::vector<Eigen::Vector3f> BoxPointsInVehicle(const Pose2& world_from_vehicle, double x, double y, double half,
                                                double top) {
  std::vector<Eigen::Vector3f> points;
  const double c = std::cos(world_from_vehicle.yaw_rad);
  const double s = std::sin(world_from_vehicle.yaw_rad);
  for (double dx = -half; dx <= half + 1e-9; dx += 0.05) {
    for (double dy = -half; dy <= half + 1e-9; dy += 0.05) {
      const double ox = x + dx - world_from_vehicle.x_m;
      const double oy = y + dy - world_from_vehicle.y_m;
      points.emplace_back(static_cast<float>(c * ox + s * oy), static_cast<float>(-s * ox + c * oy),
                          static_cast<float>(top));
    }
  }
  return points;
}

bool HasPointNear(const std::vector<Eigen::Vector3f>& points, double x, double y, double radius) {
  for (const Eigen::Vector3f& p : points) {
    if (std::hypot(p.x() - x, p.y() - y) <= radius) return true;
  }
  return false;
}

TEST(ObstacleMemoryTest, KeepsALowPalletThatTheLidarsNoLongerSee) {
  ObstacleMemory memory{ObstacleMemoryOptions()};
  // A 0.5 m pallet 6 m ahead: the front lidar (1.45 m ahead, 2.05 m high, beams down to -22.5 degrees) sees it.
  const Pose2 far{0.0, 0.0, 0.0};
  memory.Integrate(far, BoxPointsInVehicle(far, 6.0, 0.0, 0.2, 0.5));
  ASSERT_GT(memory.cells(), 0u);
  // 2 m ahead of the vehicle it is under every beam: no points, yet it is remembered where it stands.
  const Pose2 near{4.0, 0.0, 0.0};
  memory.Integrate(near, {});
  const std::vector<Eigen::Vector3f> points = memory.PointsInVehicleFrame(near);
  EXPECT_TRUE(HasPointNear(points, 2.0, 0.0, 0.3));
  for (const Eigen::Vector3f& p : points) EXPECT_NEAR(p.z(), 0.5, 1e-5);
}

TEST(ObstacleMemoryTest, ForgetsWhatTheLidarsShouldSeeButDoNot) {
  ObstacleMemory memory{ObstacleMemoryOptions()};
  const Pose2 pose{0.0, 0.0, 0.0};
  // A forklift-tall obstacle 5 m ahead drives away: the lidars would see it if it were still there.
  memory.Integrate(pose, BoxPointsInVehicle(pose, 5.0, 0.0, 0.3, 2.2));
  ASSERT_GT(memory.cells(), 0u);
  memory.Integrate(pose, {});
  EXPECT_EQ(memory.cells(), 0u);
}

TEST(ObstacleMemoryTest, AReturnInANeighbouringCellKeepsACell) {
  ObstacleMemory memory{ObstacleMemoryOptions()};
  const Pose2 pose{0.0, 0.0, 0.0};
  memory.Integrate(pose, {Eigen::Vector3f(5.05f, 0.05f, 1.0f)});
  memory.Integrate(pose, {Eigen::Vector3f(5.15f, 0.05f, 1.0f)});
  EXPECT_TRUE(HasPointNear(memory.PointsInVehicleFrame(pose), 5.05, 0.05, 1e-4));
}

TEST(ObstacleMemoryTest, KeepsWhatTheVehiclesOwnBodyHides) {
  ObstacleMemoryOptions options;
  // One lidar on the front of the body: a low obstacle just behind the vehicle is hidden by the body.
  options.lidars = {LidarMount{Eigen::Vector3d(1.45, 0.0, 2.05)}};
  ObstacleMemory memory(options);
  const Pose2 pose{0.0, 0.0, 0.0};
  memory.Integrate(pose, BoxPointsInVehicle(pose, -2.5, 0.0, 0.1, 0.6));
  memory.Integrate(pose, {});
  EXPECT_TRUE(HasPointNear(memory.PointsInVehicleFrame(pose), -2.5, 0.0, 0.2));
}

TEST(ObstacleMemoryTest, ForgetsCellsBeyondItsRange) {
  ObstacleMemory memory{ObstacleMemoryOptions()};
  const Pose2 start{0.0, 0.0, 0.0};
  memory.Integrate(start, BoxPointsInVehicle(start, 2.0, 3.0, 0.1, 0.3));
  ASSERT_GT(memory.cells(), 0u);
  const Pose2 away{-20.0, 0.0, 0.0};
  memory.Integrate(away, {});
  EXPECT_EQ(memory.cells(), 0u);
}

TEST(ObstacleMemoryTest, FollowsTheVehiclesTurns) {
  ObstacleMemory memory{ObstacleMemoryOptions()};
  const Pose2 first{1.0, 2.0, 0.0};
  memory.Integrate(first, BoxPointsInVehicle(first, 7.0, 2.0, 0.0, 0.3));
  // Turned left by 90 degrees and moved 4 m on: the pallet is now 2 m to the vehicle's right.
  const Pose2 turned{5.0, 4.0, M_PI / 2};
  memory.Integrate(turned, {});
  EXPECT_TRUE(HasPointNear(memory.PointsInVehicleFrame(turned), -2.0, -2.0, 1e-4));
}

TEST(ObstacleMemoryTest, ThinningKeepsOnePointPerCellInTheBandAndTheHighest) {
  PointCloud cloud;
  cloud.frame = "base_link";
  cloud.points = {{3.01f, 1.01f, 0.4f, 0.f}, {3.02f, 1.03f, 0.9f, 0.f}, {3.03f, 1.02f, 0.02f, 0.f},
                  {5.0f, 0.0f, 3.5f, 0.f},   {20.0f, 0.0f, 1.0f, 0.f},  {-4.05f, -2.05f, 1.2f, 0.f}};
  const std::vector<Eigen::Vector3f> thinned = ThinObstaclePoints(cloud, ObstacleMemoryOptions());
  ASSERT_EQ(thinned.size(), 2u);
  EXPECT_NEAR(thinned[0].x(), -4.05, 1e-5);
  EXPECT_NEAR(thinned[1].z(), 0.9, 1e-5);  // the floor return and the lower point of that cell are dropped
}

TEST(ObstacleMemoryTest, BadOptionsNameTheField) {
  ObstacleMemoryOptions options;
  options.cell_size_m = 0.0;
  EXPECT_THAT(ValidateObstacleMemoryOptions(options).message(), ::testing::HasSubstr("cell_size_m"));
  options = ObstacleMemoryOptions();
  options.lidars.clear();
  EXPECT_THAT(ValidateObstacleMemoryOptions(options).message(), ::testing::HasSubstr("lidar"));
  options = ObstacleMemoryOptions();
  options.lidar_half_vertical_fov_rad = 2.0;
  EXPECT_THAT(ValidateObstacleMemoryOptions(options).message(), ::testing::HasSubstr("lidar_half_vertical_fov_rad"));
  EXPECT_TRUE(ValidateObstacleMemoryOptions(ObstacleMemoryOptions()).ok());
}

// The controller's ego image keeps the pallet once it is under the beams; with the latest scan only it is gone.
TEST(ObstacleMemoryTest, TheEgoImageShowsRememberedObstaclesOnlyWhenAsked) {
  for (const bool remember : {true, false}) {
    VehicleControllerOptions options;
    options.remember_obstacles = remember;
    VehicleController controller("agv-1", options, nullptr, nullptr, nullptr);
    const Pose2 far{0.0, 0.0, 0.0};
    controller.UpdateSensing(far, BoxPointsInVehicle(far, 6.0, 0.0, 0.2, 0.5), 0.0, 0.0);
    const Pose2 near{4.0, 0.0, 0.0};
    controller.UpdateSensing(near, {}, 0.0, 0.1);
    const EgoImage ego = controller.BuildEgoImage();
    int row = 0;
    int column = 0;
    ASSERT_TRUE(ego.VehicleToPixel(Eigen::Vector2d(2.0, 0.0), &row, &column));
    EXPECT_EQ(ego.at(EgoImage::kObstacles, row, column), remember ? 1.0f : 0.0f) << "remember " << remember;
  }
}

}  // namespace
}  // namespace rackscan::navigation
