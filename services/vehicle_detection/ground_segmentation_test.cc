#include "services/vehicle_detection/ground_segmentation.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"
#include "services/vehicle_detection/object_clustering.h"
#include "services/vehicle_detection/synthetic_scan.h"

namespace rackscan::vehicle_detection {
namespace {

struct Confusion {
  int floor = 0;
  int floor_as_ground = 0;
  int object = 0;           // Object points well above the floor.
  int object_as_obstacle = 0;
};

Confusion Score(const PointCloud& cloud, const GroundSegmentation& ground, double floor_z_at_x0,
                double ramp_start_x, double slope) {
  Confusion c;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.object_ids[i] < 0) {
      ++c.floor;
      c.floor_as_ground += ground.labels[i] == PointLabel::kGround;
    } else {
      // Map frame = vehicle frame here; floor height below the point.
      const double floor_z = floor_z_at_x0 + slope * std::max(0.0, cloud.points[i].x - ramp_start_x);
      if (cloud.points[i].z - floor_z < 0.25) continue;
      ++c.object;
      c.object_as_obstacle += ground.labels[i] == PointLabel::kObstacle;
    }
  }
  return c;
}

TEST(GroundSegmentationTest, SeparatesAFlatFloorFromBoxesOnIt) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, 2.0, 0.3}, 4.5, 1.8, 1.5, 0.0});
  scene.boxes.push_back(testing::SyntheticBox{Pose2{-6.0, -4.0, 0.0}, 1.2, 1.0, 0.4, 0.0});  // A pallet.
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, 1);
  const GroundSegmentation ground = *SegmentGround(cloud, GroundSegmentationOptions());
  const Confusion c = Score(cloud, ground, 0.0, 1e9, 0.0);
  ASSERT_GT(c.floor, 10000);
  ASSERT_GT(c.object, 100);
  EXPECT_GT(static_cast<double>(c.floor_as_ground) / c.floor, 0.995);
  EXPECT_GT(static_cast<double>(c.object_as_obstacle) / c.object, 0.99);
  EXPECT_EQ(ground.num_ground + ground.num_obstacle, static_cast<int>(cloud.size()) -
                                                         static_cast<int>(std::count(ground.labels.begin(),
                                                                                     ground.labels.end(),
                                                                                     PointLabel::kIgnored)));
}

// Segmenting into a result that holds another, larger scan gives the same labels and heights as a fresh one.
TEST(GroundSegmentationTest, SegmentingIntoAReusedResultGivesTheFreshResult) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, 2.0, 0.3}, 4.5, 1.8, 1.5, 0.0});
  testing::SyntheticScene other;
  other.boxes.push_back(testing::SyntheticBox{Pose2{-3.0, 1.0, 0.0}, 1.2, 1.0, 0.4, 0.0});
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, 3);
  const PointCloud larger =
      testing::SimulateScan(other, Pose2{}, {testing::LidarSpec(), testing::LidarSpec()}, 4);
  ASSERT_GT(larger.size(), cloud.size());
  const GroundSegmentation fresh = *SegmentGround(cloud, GroundSegmentationOptions());
  GroundSegmentation reused;
  ASSERT_TRUE(SegmentGround(larger, GroundSegmentationOptions(), &reused).ok());
  ASSERT_TRUE(SegmentGround(cloud, GroundSegmentationOptions(), &reused).ok());
  EXPECT_EQ(reused.labels, fresh.labels);
  EXPECT_EQ(reused.range_m, fresh.range_m);
  EXPECT_EQ(reused.azimuth_rad, fresh.azimuth_rad);
  EXPECT_EQ(reused.height_above_ground_m, fresh.height_above_ground_m);
  EXPECT_EQ(reused.cell_of_point, fresh.cell_of_point);
  EXPECT_EQ(reused.ground_z_m, fresh.ground_z_m);
  EXPECT_EQ(reused.num_ground, fresh.num_ground);
  EXPECT_EQ(reused.num_obstacle, fresh.num_obstacle);
}

TEST(GroundSegmentationTest, FollowsARampAndStillFindsABoxStandingOnIt) {
  testing::SyntheticScene scene;
  scene.ramp_start_x_m = 4.0;
  scene.ramp_slope = 0.15;  // 8.5 degrees, steeper than warehouse ramps.
  // A box on the ramp at x = 12 m, where the floor is 1.2 m up.
  scene.boxes.push_back(testing::SyntheticBox{Pose2{12.0, -3.0, 0.0}, 1.5, 1.5, 1.0, 1.2});
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, 2);
  const GroundSegmentation ground = *SegmentGround(cloud, GroundSegmentationOptions());
  const Confusion c = Score(cloud, ground, 0.0, 4.0, 0.15);
  int ramp_points = 0;
  int ramp_as_ground = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.object_ids[i] < 0 && cloud.points[i].x > 6.0) {
      ++ramp_points;
      ramp_as_ground += ground.labels[i] == PointLabel::kGround;
    }
  }
  ASSERT_GT(ramp_points, 2000);
  EXPECT_GT(static_cast<double>(ramp_as_ground) / ramp_points, 0.98) << "the ramp is floor, not an obstacle";
  ASSERT_GT(c.object, 50);
  EXPECT_GT(static_cast<double>(c.object_as_obstacle) / c.object, 0.95);
}

TEST(GroundSegmentationTest, CallsAKerbTallerThanTheStepAnObstacle) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{7.0, 0.0, M_PI / 2}, 10.0, 0.5, 0.35, 0.0});
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, 3);
  const GroundSegmentation ground = *SegmentGround(cloud, GroundSegmentationOptions());
  int top = 0;
  int top_as_obstacle = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.object_ids[i] == 0 && cloud.points[i].z > 0.3) {
      ++top;
      top_as_obstacle += ground.labels[i] == PointLabel::kObstacle;
    }
  }
  ASSERT_GT(top, 50);
  EXPECT_GT(static_cast<double>(top_as_obstacle) / top, 0.95);
}

TEST(GroundSegmentationTest, RejectsNonFiniteCoordinates) {
  PointCloud cloud;
  cloud.points.push_back(CloudPoint{1.0f, std::nanf(""), 0.0f, 0.0f});
  EXPECT_EQ(SegmentGround(cloud, GroundSegmentationOptions()).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(FastAtan2Test, MatchesStdAtan2) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(-50.0f, 50.0f);
  for (int i = 0; i < 100000; ++i) {
    const float y = u(rng);
    const float x = u(rng);
    ASSERT_NEAR(FastAtan2(y, x), std::atan2(y, x), 2e-5) << y << ", " << x;
  }
}

TEST(ObjectClusteringTest, SeparatesTwoBoxesAndKeepsEachWhole) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, 3.0, 0.0}, 3.0, 1.2, 2.0, 0.0});
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, -1.0, 0.0}, 3.0, 1.2, 2.0, 0.0});  // 2.8 m apart.
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, 4);
  const GroundSegmentation ground = *SegmentGround(cloud, GroundSegmentationOptions());
  ObjectClusterer clusterer(ClusteringOptions{});
  const std::vector<ClusteredObject> objects = clusterer.Cluster(cloud, ground);
  // Every object is pure; the largest object of each box holds most of its points (the roof seen at the far
  // end may form a separate fragment).
  std::vector<size_t> largest(2, 0);
  std::vector<size_t> total(2, 0);
  for (const ClusteredObject& object : objects) {
    const int box = cloud.object_ids[object.point_indices.front()];
    ASSERT_GE(box, 0);
    for (int index : object.point_indices) EXPECT_EQ(cloud.object_ids[index], box);
    largest[box] = std::max(largest[box], object.point_indices.size());
    total[box] += object.point_indices.size();
  }
  for (int box = 0; box < 2; ++box) {
    ASSERT_GT(total[box], 0u);
    EXPECT_GT(static_cast<double>(largest[box]) / total[box], 0.9);
  }
  // The clusterer is reusable.
  EXPECT_EQ(clusterer.Cluster(cloud, ground).size(), objects.size());
}

TEST(ObjectClusteringTest, DropsComponentsSmallerThanMinPoints) {
  PointCloud cloud;
  GroundSegmentation ground;
  for (int i = 0; i < 3; ++i) cloud.points.push_back(CloudPoint{5.0f + 0.05f * i, 0.0f, 1.0f, 0.0f});
  for (int i = 0; i < 6; ++i) cloud.points.push_back(CloudPoint{-5.0f, 0.05f * i, 1.0f, 0.0f});
  ground.labels.assign(cloud.size(), PointLabel::kObstacle);
  ground.height_above_ground_m.assign(cloud.size(), 1.0f);
  ClusteringOptions options;
  options.min_points = 4;
  ObjectClusterer clusterer(options);
  const auto objects = clusterer.Cluster(cloud, ground);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_EQ(objects[0].point_indices.size(), 6u);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
