#include "services/vehicle_detection/vehicle_fitter.h"

#include <cmath>
#include <optional>
#include <vector>

#include "gtest/gtest.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/object_clustering.h"
#include "services/vehicle_detection/synthetic_scan.h"
#include "services/vehicle_detection/virtual_scan.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// The lidar points on box 0 (its visible L-shaped sides), map frame = vehicle frame at the origin.
ScanEvidence VisibleSides(const testing::SyntheticBox& box, uint64_t seed) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(box);
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, seed);
  ScanEvidence evidence;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.object_ids[i] == 0) evidence.points_map_m.emplace_back(cloud.points[i].x, cloud.points[i].y);
  }
  ThinPoints(160, &evidence.points_map_m);
  return evidence;
}

// Yaw error modulo pi (a rectangle looks the same turned around).
double YawErrorDeg(double a, double b) { return std::abs(WrapAngleRad(2.0 * (a - b))) / 2.0 * kDegPerRad; }

TEST(VehicleFitterTest, RecoversThePoseOfALShapedCarWithinCentimetres) {
  const DetectorOptions options = RoadCarOptions();
  const VehicleFitter fitter(VirtualScanType::kImproved, options.model, options.scaling_series);
  const Pose2 poses[] = {{10.0, -4.0, 1.0}, {8.0, 8.0, 2.0}, {6.0, -6.0, -1.2}, {-9.0, 5.0, 0.6}, {15.0, 6.0, -0.5}};
  uint64_t seed = 1;
  for (const Pose2& truth : poses) {
    testing::SyntheticBox box;
    box.pose_map = truth;
    const ScanEvidence evidence = VisibleSides(box, seed);
    const VehicleFit fit = fitter.FitCluster(evidence, evidence.points_map_m, seed++);
    EXPECT_LT(std::hypot(fit.pose_map.x_m - truth.x_m, fit.pose_map.y_m - truth.y_m), 0.06)
        << truth.x_m << ", " << truth.y_m;
    EXPECT_LT(YawErrorDeg(fit.pose_map.yaw_rad, truth.yaw_rad), 2.0) << truth.x_m << ", " << truth.y_m;
    EXPECT_GT(fit.support_points, 100);
  }
}

TEST(VehicleFitterTest, RecoversTheSimulatorsForkliftWithTheWarehousePreset) {
  const DetectorOptions options = WarehouseForkliftOptions();
  const VehicleFitter fitter(VirtualScanType::kImproved, options.model, options.scaling_series);
  // The simulator's forklift as the lidar sees it (1.62 x 1.15 m: chassis and mast, the forks under the ground
  // threshold), at 31 degrees azimuth with its side well in view. (Seen nearly end-on, a body this close to
  // square is ambiguous by 90 degrees for one fit; the detector keeps the rotated fit as a second hypothesis and
  // the direction of motion decides.) Measured over these 8 scans: mean centre error 4 cm with the 1.8 x 1.15 m
  // preset, 12 cm with the earlier 1.8 x 1.0 m, whose sides the forklift's points overhang.
  constexpr double kYawRad = 2.0;
  constexpr double kForkliftSeenLengthM = 1.62;
  constexpr double kForkliftSeenWidthM = 1.15;
  double summed_centre_error_m = 0.0;
  constexpr int kScans = 8;
  for (uint64_t seed = 1; seed <= kScans; ++seed) {
    testing::SyntheticBox box{Pose2{5.0, 3.0, kYawRad}, kForkliftSeenLengthM, kForkliftSeenWidthM, 2.1, 0.0};
    const ScanEvidence evidence = VisibleSides(box, seed);
    const VehicleFit fit = fitter.FitCluster(evidence, evidence.points_map_m, seed);
    summed_centre_error_m += std::hypot(fit.pose_map.x_m - 5.0, fit.pose_map.y_m - 3.0);
    EXPECT_LT(YawErrorDeg(fit.pose_map.yaw_rad, kYawRad), 2.0) << "seed " << seed;
  }
  EXPECT_LT(summed_centre_error_m / kScans, 0.08);
}

struct SlideScene {
  std::vector<Eigen::Vector2d> points_map;  // Every obstacle point; the ego vehicle at the origin.
  std::optional<VirtualScan> scan;
};

SlideScene SceneWith(const testing::SyntheticBox& box, uint64_t seed) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(box);
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {testing::LidarSpec()}, seed);
  const GroundSegmentation ground = *SegmentGround(cloud, GroundSegmentationOptions());
  ObjectClusterer clusterer(ClusteringOptions{});
  const std::vector<ClusteredObject> objects = clusterer.Cluster(cloud, ground);
  SlideScene result;
  for (const ClusteredObject& object : objects) {
    for (int i : object.point_indices) result.points_map.emplace_back(cloud.points[i].x, cloud.points[i].y);
  }
  result.scan.emplace(*VirtualScan::Build(cloud, ground, objects, VirtualScanOptions()));
  return result;
}

// A 0.5 m deep, 1.6 m high block 2.5 m ahead (a tugger's cab, its low body hidden under the lowest beam) fitted
// with the model's rectangle behind it: the floor before the block was never seen at body height, so the
// rectangle may slide towards the ego vehicle until its far end reaches the block's back, and the middle of
// that slide, the block's centre, is reported. Without the blind-zone test the floor before the block counts as
// seen free and the fit stays where it is, give or take one 0.1 m slide step (the floor is known in 0.2 m bins,
// and the one holding the block's front is occupied).
TEST(VehicleFitterTest, CentreOfFeasibleSlideMovesARectangleSeenAsOneEndBlockToTheMiddleOfItsSlide) {
  const DetectorOptions options = WarehouseForkliftOptions();
  const SlideScene cab = SceneWith(testing::SyntheticBox{Pose2{2.75, 0.0, 0.0}, 0.5, 1.0, 1.6, 0.0}, 51);
  const Pose2 behind_the_block{2.5 + 0.5 * options.model.length_m, 0.0, 0.0};
  DifferencingOptions differencing = options.differencing;
  differencing.lidar_height_m = testing::LidarSpec().mount_in_vehicle_m.z();
  const Pose2 slid =
      CentreOfFeasibleSlide(behind_the_block, cab.points_map, *cab.scan, Pose2{}, options.model, differencing);
  EXPECT_NEAR(slid.x_m, 2.75, 0.2) << "the middle of 2.5 m + L/2 (block at the near face) and 3.0 m - L/2 (at the far face)";
  EXPECT_NEAR(slid.y_m, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(slid.yaw_rad, 0.0);

  differencing.lidar_height_m = 0.0;
  const Pose2 kept =
      CentreOfFeasibleSlide(behind_the_block, cab.points_map, *cab.scan, Pose2{}, options.model, differencing);
  EXPECT_NEAR(kept.x_m, behind_the_block.x_m, 0.1 + 1e-9);
  EXPECT_GT(std::abs(slid.x_m - kept.x_m), 0.5) << "the blind-zone test is what lets the rectangle slide";
}

// A forklift-sized box seen whole from 8 m: its near face and the free floor before it pin the rectangle.
TEST(VehicleFitterTest, CentreOfFeasibleSlideKeepsAWholeVehicleWhereItWasFitted) {
  const DetectorOptions options = WarehouseForkliftOptions();
  const Pose2 truth{8.0, 0.0, 0.0};
  const SlideScene forklift = SceneWith(testing::SyntheticBox{truth, 2.4, 1.1, 2.0, 0.0}, 52);
  DifferencingOptions differencing = options.differencing;
  differencing.lidar_height_m = testing::LidarSpec().mount_in_vehicle_m.z();
  const Pose2 slid =
      CentreOfFeasibleSlide(truth, forklift.points_map, *forklift.scan, Pose2{}, options.model, differencing);
  EXPECT_NEAR(slid.x_m, truth.x_m, 0.1);
}

// A cart's 1.2 x 0.8 m outline under the 2.4 x 1.1 m model rotated by 90 degrees: the slack is 2.4 - 0.8 m along
// the rectangle's length (map y) and 1.1 - 1.2 m, nil, across it (map x). Points beyond the rectangle are no
// part of the measurement. Seen whole, a forklift-sized outline leaves only the fit's own noise.
TEST(VehicleFitterTest, FittedCentreCovarianceHoldsTheSlackThePointsLeaveAlongEachAxis) {
  const MeasurementModelOptions model = WarehouseForkliftOptions().model;
  const double sigma_m = 0.15;
  auto outline = [](double length_m, double width_m) {
    std::vector<Eigen::Vector2d> points;
    for (int i = 0; i <= 10; ++i) {
      const double t = i / 10.0;
      points.push_back({(t - 0.5) * length_m, -0.5 * width_m});
      points.push_back({(t - 0.5) * length_m, 0.5 * width_m});
      points.push_back({-0.5 * length_m, (t - 0.5) * width_m});
      points.push_back({0.5 * length_m, (t - 0.5) * width_m});
    }
    return points;
  };
  std::vector<Eigen::Vector2d> cart = outline(1.2, 0.8);
  cart.push_back({0.0, 5.0});  // a rack upright 5 m away
  const Eigen::Matrix2d across_the_cart = FittedCentreCovariance(Pose2{0.0, 0.0, 0.5 * M_PI}, cart, model, sigma_m);
  const double slack_m = model.length_m - 0.8;
  EXPECT_NEAR(across_the_cart(1, 1), sigma_m * sigma_m + slack_m * slack_m / 12.0, 1e-9);
  EXPECT_NEAR(across_the_cart(0, 0), sigma_m * sigma_m, 1e-9);
  EXPECT_NEAR(across_the_cart(0, 1), 0.0, 1e-9);

  const Eigen::Matrix2d forklift =
      FittedCentreCovariance(Pose2{0.0, 0.0, 0.0}, outline(model.length_m, model.width_m), model, sigma_m);
  EXPECT_TRUE(forklift.isApprox(Eigen::Matrix2d::Identity() * sigma_m * sigma_m, 1e-9));

  const Eigen::Matrix2d nothing_seen = FittedCentreCovariance(Pose2{}, {}, model, sigma_m);
  EXPECT_NEAR(nothing_seen(0, 0), sigma_m * sigma_m + model.length_m * model.length_m / 12.0, 1e-9);
  EXPECT_NEAR(nothing_seen(1, 1), sigma_m * sigma_m + model.width_m * model.width_m / 12.0, 1e-9);
}

TEST(VehicleFitterTest, CentroidAndPrincipalAxisFollowAnElongatedCloud) {
  std::vector<Eigen::Vector2d> points;
  for (int i = -10; i <= 10; ++i) points.push_back(Pose2{2.0, 1.0, 0.3}.Apply({0.2 * i, (i % 2) * 0.05}));
  const Pose2 axis = CentroidAndPrincipalAxis(points);
  EXPECT_NEAR(axis.x_m, 2.0, 0.03);
  EXPECT_NEAR(axis.y_m, 1.0, 0.03);
  EXPECT_LT(YawErrorDeg(axis.yaw_rad, 0.3), 1.0);
}

TEST(VehicleFitterTest, ThinPointsKeepsAnEvenSpread) {
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 1000; ++i) points.emplace_back(i, 0);
  ThinPoints(10, &points);
  ASSERT_EQ(points.size(), 10u);
  EXPECT_EQ(points.front().x(), 0);
  EXPECT_EQ(points.back().x(), 900);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
