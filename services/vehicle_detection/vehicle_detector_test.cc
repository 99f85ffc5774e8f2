#include "services/vehicle_detection/vehicle_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/vehicle_detection/synthetic_scan.h"
#include "services/vehicle_detection/track_duplicates.h"

namespace rackscan::vehicle_detection {
namespace {

using testing::LidarSpec;
using testing::SimulateScan;
using testing::SyntheticBox;
using testing::SyntheticScene;

constexpr double kScanPeriodS = 0.1;
constexpr double kDegPerRad = 180.0 / M_PI;

struct MovingBox {
  SyntheticBox box;                                     // Pose at t = 0.
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
};

SyntheticScene SceneAt(const std::vector<MovingBox>& boxes, double t_s) {
  SyntheticScene scene;
  for (const MovingBox& moving : boxes) {
    SyntheticBox box = moving.box;
    box.pose_map.x_m += moving.velocity_mps.x() * t_s;
    box.pose_map.y_m += moving.velocity_mps.y() * t_s;
    scene.boxes.push_back(box);
  }
  return scene;
}

// Runs `num_scans` scans with the ego vehicle moving at `ego_velocity_mps` from `ego_start` and returns every
// scan's result.
std::vector<DetectionResult> RunScans(VehicleDetector* detector, const std::vector<MovingBox>& boxes, int num_scans,
                                      const Pose2& ego_start, const Eigen::Vector2d& ego_velocity_mps,
                                      uint64_t seed, const std::vector<LidarSpec>& lidars = {LidarSpec()}) {
  std::vector<DetectionResult> results;
  for (int k = 0; k < num_scans; ++k) {
    const double t = k * kScanPeriodS;
    const Pose2 ego{ego_start.x_m + ego_velocity_mps.x() * t, ego_start.y_m + ego_velocity_mps.y() * t,
                    ego_start.yaw_rad};
    const PointCloud cloud = SimulateScan(SceneAt(boxes, t), ego, lidars, seed + k);
    absl::StatusOr<DetectionResult> result = detector->ProcessScan(cloud, ego, 100.0 + t);
    EXPECT_TRUE(result.ok()) << result.status();
    if (result.ok()) results.push_back(*result);
  }
  return results;
}

std::unique_ptr<VehicleDetector> MakeDetector(const DetectorOptions& options) {
  absl::StatusOr<std::unique_ptr<VehicleDetector>> detector = VehicleDetector::Create(options);
  EXPECT_TRUE(detector.ok()) << detector.status();
  return std::move(*detector);
}

TEST(VehicleDetectorTest, DetectsAMovingCarOnTheThirdScanWithItsVelocity) {
  auto detector = MakeDetector(RoadCarOptions());
  constexpr double kHeadingRad = -0.5;
  constexpr double kSpeedMps = 8.0;
  MovingBox car;
  car.box.pose_map = Pose2{12.0, 6.0, kHeadingRad};
  car.velocity_mps = Eigen::Vector2d(kSpeedMps * std::cos(kHeadingRad), kSpeedMps * std::sin(kHeadingRad));
  const auto results = RunScans(detector.get(), {car}, 8, Pose2{}, Eigen::Vector2d::Zero(), 11);
  ASSERT_EQ(results.size(), 8u);
  EXPECT_TRUE(results[0].vehicles.empty());
  EXPECT_TRUE(results[1].vehicles.empty()) << "a vehicle needs the third scan's motion consistency";
  ASSERT_EQ(results[2].vehicles.size(), 1u);
  const DynamicVehicle& vehicle = results[2].vehicles[0];
  const Eigen::Vector2d truth = Eigen::Vector2d(12.0, 6.0) + 2 * kScanPeriodS * car.velocity_mps;
  EXPECT_LT((Eigen::Vector2d(vehicle.pose_map.x_m, vehicle.pose_map.y_m) - truth).norm(), 0.15);
  EXPECT_LT(std::abs(WrapAngleRad(vehicle.pose_map.yaw_rad - kHeadingRad)) * kDegPerRad, 3.0);
  EXPECT_LT((vehicle.velocity_map_mps - car.velocity_mps).norm(), 0.5) << "from two 0.1 s baselines";
  EXPECT_DOUBLE_EQ(vehicle.length_m, 4.5);
  EXPECT_GT(vehicle.confidence, 0.2);
  EXPECT_LE(vehicle.confidence, 1.0);
  // Tracking smooths the velocity.
  ASSERT_EQ(results.back().vehicles.size(), 1u);
  EXPECT_LT((results.back().vehicles[0].velocity_map_mps - car.velocity_mps).norm(), 0.3);
  EXPECT_EQ(results.back().vehicles[0].id, vehicle.id);
}

TEST(VehicleDetectorTest, DetectsAForkliftDrivingAtWalkingPaceWhileTheEgoVehicleMoves) {
  auto detector = MakeDetector(WarehouseForkliftOptions());
  MovingBox forklift;
  forklift.box = SyntheticBox{Pose2{9.0, -3.0, M_PI / 2}, 3.0, 1.2, 2.1, 0.0};
  forklift.velocity_mps = Eigen::Vector2d(0.0, 2.0);
  const auto results = RunScans(detector.get(), {forklift}, 6, Pose2{0, 0, 0.1}, Eigen::Vector2d(1.0, 0.1), 21);
  ASSERT_EQ(results.size(), 6u);
  ASSERT_EQ(results.back().vehicles.size(), 1u);
  const DynamicVehicle& vehicle = results.back().vehicles[0];
  EXPECT_LT((vehicle.velocity_map_mps - forklift.velocity_mps).norm(), 0.3);
  EXPECT_LT(std::abs(WrapAngleRad(vehicle.pose_map.yaw_rad - M_PI / 2)) * kDegPerRad, 5.0);
}

// A truck creeping at 0.6 m/s, 7 m from the parked ego vehicle: in the preset's 0.25 s to the reference scan it
// moves 0.15 m, within the differencing's +-1 bin tolerance, so only the second differencing, against a scan
// 1 s old, finds it (the case of a truck following the AGV at its pace, whose place relative to the AGV stays
// the same).
TEST(VehicleDetectorTest, ASlowTruckIsFoundByTheSecondDifferencingOnly) {
  for (const double slow_interval_s : {1.0, 0.0}) {
    DetectorOptions options = WarehouseForkliftOptions();
    options.motion.slow_difference_interval_s = slow_interval_s;
    auto detector = MakeDetector(options);
    MovingBox truck;
    truck.box = SyntheticBox{Pose2{7.0, -1.0, M_PI / 2}, 1.8, 1.0, 1.8, 0.0};
    truck.velocity_mps = Eigen::Vector2d(0.0, 0.45);
    const auto results = RunScans(detector.get(), {truck}, 30, Pose2{}, Eigen::Vector2d::Zero(), 61);
    int reported = 0;
    for (const DetectionResult& result : results) {
      for (const DynamicVehicle& vehicle : result.vehicles) {
        ++reported;
        EXPECT_LT((vehicle.velocity_map_mps - truck.velocity_mps).norm(), 0.3);
      }
    }
    if (slow_interval_s > 0.0) {
      EXPECT_GE(reported, 10) << "from the scan 1 s old on, less the third scan's consistency";
    } else {
      EXPECT_EQ(reported, 0) << "the 0.25 s differencing alone does not see it";
    }
  }
}

// A cart shorter than the model (1.2 x 0.8 m against 1.8 x 1.0 m), driving away and seen from behind: its 0.8 m
// rear face can be fitted by either side of the model, and with the 2.4 x 1.1 m model of before it was fitted
// by the long side, across the cart. It drives along its body, so once the track's velocity has settled the
// reported heading is the rectangle axis along the travel, with the sides swapped to match when that is the
// width axis, and the velocity runs along that heading (the rectangle's sideways slides are not motion).
TEST(VehicleDetectorTest, AVehicleShorterThanTheModelIsHeadedAlongItsTravel) {
  auto detector = MakeDetector(WarehouseForkliftOptions());
  constexpr double kSpeedMps = 1.0;
  MovingBox cart;
  cart.box = SyntheticBox{Pose2{4.0, 0.0, 0.0}, 1.2, 0.8, 0.9, 0.0};
  cart.velocity_mps = Eigen::Vector2d(kSpeedMps, 0.0);
  const auto results = RunScans(detector.get(), {cart}, 20, Pose2{}, Eigen::Vector2d::Zero(), 41);
  int settled = 0;
  for (size_t k = 14; k < results.size(); ++k) {
    for (const DynamicVehicle& vehicle : results[k].vehicles) {
      ++settled;
      EXPECT_LT(std::abs(WrapAngleRad(vehicle.pose_map.yaw_rad)) * kDegPerRad, 15.0)
          << "scan " << k << ", velocity " << vehicle.velocity_map_mps.transpose();
      const MeasurementModelOptions& model = WarehouseForkliftOptions().model;
      EXPECT_TRUE((vehicle.length_m == model.length_m && vehicle.width_m == model.width_m) ||
                  (vehicle.length_m == model.width_m && vehicle.width_m == model.length_m))
          << "the reported sides are the fitted rectangle's: " << vehicle.length_m << " x " << vehicle.width_m;
      const Eigen::Vector2d heading(std::cos(vehicle.pose_map.yaw_rad), std::sin(vehicle.pose_map.yaw_rad));
      EXPECT_NEAR(heading.x() * vehicle.velocity_map_mps.y() - heading.y() * vehicle.velocity_map_mps.x(), 0.0, 1e-9);
      EXPECT_LT((vehicle.velocity_map_mps - cart.velocity_mps).norm(), 0.3) << "scan " << k;
    }
  }
  EXPECT_GE(settled, 5);
}

// Near the AGV, where the lowest beam has not reached the floor yet, a low object's flat top is seen only
// along the line where that beam grazes it, and the line moves with the AGV. A plate 2 cm thick at 1.13 m,
// driving beside the AGV at its speed, stands for that line: it is no vehicle. The same footprint as a body
// standing on the floor, at the same place and speed, is one.
TEST(VehicleDetectorTest, AFlatSliverNearTheAgvIsNoVehicleButABodyIs) {
  LidarSpec roof_lidar;
  roof_lidar.mount_in_vehicle_m = Eigen::Vector3d(0.0, 0.0, 2.05);
  const Eigen::Vector2d ego_velocity(1.0, 0.0);
  for (const bool flat : {true, false}) {
    auto detector = MakeDetector(WarehouseForkliftOptions());
    MovingBox object;
    object.box = flat ? SyntheticBox{Pose2{1.5, 2.8, 0.0}, 1.8, 0.9, 0.02, 1.13}
                      : SyntheticBox{Pose2{1.5, 2.8, 0.0}, 1.8, 0.9, 1.15, 0.0};
    object.velocity_mps = ego_velocity;
    const auto results = RunScans(detector.get(), {object}, 15, Pose2{}, ego_velocity, 51, {roof_lidar});
    int reported = 0;
    for (const DetectionResult& result : results) reported += static_cast<int>(result.vehicles.size());
    if (flat) {
      EXPECT_EQ(reported, 0) << "a flat sliver near the AGV";
    } else {
      EXPECT_GE(reported, 5) << "a body at the same place and speed";
    }
  }
}

TEST(VehicleDetectorTest, ReportsNothingForStaticBoxesWhileTheEgoVehicleDrives) {
  auto detector = MakeDetector(RoadCarOptions());
  std::vector<MovingBox> parked(3);
  parked[0].box.pose_map = Pose2{12.0, 4.0, 0.2};
  parked[1].box.pose_map = Pose2{-8.0, -5.0, 1.2};
  parked[2].box = SyntheticBox{Pose2{20.0, -6.0, 0.0}, 1.2, 1.2, 1.0, 0.0};
  const auto results = RunScans(detector.get(), parked, 6, Pose2{0, 0, 0.05}, Eigen::Vector2d(5.0, 0.3), 31);
  ASSERT_EQ(results.size(), 6u);
  for (const DetectionResult& result : results) EXPECT_TRUE(result.vehicles.empty());
}

TEST(VehicleDetectorTest, KeepsTheSameIdWhileTrackingAVehicle) {
  auto detector = MakeDetector(RoadCarOptions());
  MovingBox car;
  car.box.pose_map = Pose2{-15.0, 6.0, 0.0};
  car.velocity_mps = Eigen::Vector2d(6.0, 0.0);
  const auto results = RunScans(detector.get(), {car}, 8, Pose2{}, Eigen::Vector2d::Zero(), 41);
  std::set<int64_t> ids;
  int scans_with_vehicle = 0;
  for (const DetectionResult& result : results) {
    for (const DynamicVehicle& vehicle : result.vehicles) ids.insert(vehicle.id);
    scans_with_vehicle += result.vehicles.empty() ? 0 : 1;
  }
  EXPECT_EQ(ids.size(), 1u);
  EXPECT_GE(scans_with_vehicle, 5);
  ASSERT_FALSE(results.back().vehicles.empty());
  EXPECT_GE(results.back().vehicles[0].age_scans, 5);
}

// A car driving behind a long low wall: in the xy plane the wall hides it completely (every segment's
// nearest return is the wall), but the lidar sees its roof over the wall.
std::vector<MovingBox> CarBehindLowWall() {
  MovingBox wall;
  wall.box = SyntheticBox{Pose2{8.0, 0.0, M_PI / 2}, 30.0, 0.4, 0.8, 0.0};
  MovingBox car;
  car.box = SyntheticBox{Pose2{14.0, -2.0, M_PI / 2}, 4.5, 1.8, 1.6, 0.0};
  car.velocity_mps = Eigen::Vector2d(0.0, 6.0);
  return {wall, car};
}

TEST(VehicleDetectorTest, ImprovedVirtualScanFindsAVehicleHiddenBehindALowerObject) {
  DetectorOptions options = RoadCarOptions();
  options.virtual_scan.type = VirtualScanType::kImproved;
  auto detector = MakeDetector(options);
  const auto results = RunScans(detector.get(), CarBehindLowWall(), 6, Pose2{}, Eigen::Vector2d::Zero(), 51);
  ASSERT_EQ(results.size(), 6u);
  ASSERT_EQ(results.back().vehicles.size(), 1u);
  EXPECT_LT((results.back().vehicles[0].velocity_map_mps - Eigen::Vector2d(0.0, 6.0)).norm(), 0.5);
  EXPECT_NEAR(results.back().vehicles[0].pose_map.x_m, 14.0, 0.15);
}

TEST(VehicleDetectorTest, NoVehicleIsReportedWithItsCentreInAKeepOutZone) {
  MovingBox car;
  car.box.pose_map = Pose2{12.0, 6.0, -0.5};
  car.velocity_mps = Eigen::Vector2d(8.0 * std::cos(-0.5), 8.0 * std::sin(-0.5));
  DetectorOptions options = RoadCarOptions();
  auto free_detector = MakeDetector(options);
  const auto free_results = RunScans(free_detector.get(), {car}, 6, Pose2{}, Eigen::Vector2d::Zero(), 11);
  ASSERT_EQ(free_results.back().vehicles.size(), 1u) << "found without a zone";
  // A zone over the car's whole path (it moves 8 m/s x 0.5 s = 4 m).
  options.keep_out_zones.push_back(KeepOutZone{Pose2{13.8, 5.0, -0.5}, 12.0, 6.0});
  auto zoned_detector = MakeDetector(options);
  const auto zoned_results = RunScans(zoned_detector.get(), {car}, 6, Pose2{}, Eigen::Vector2d::Zero(), 11);
  for (const DetectionResult& result : zoned_results) EXPECT_TRUE(result.vehicles.empty());
  EXPECT_GT(zoned_results.back().statistics.rejected_by_keep_out + zoned_results[2].statistics.rejected_by_keep_out,
            0);
  DetectorOptions bad = RoadCarOptions();
  bad.keep_out_zones.push_back(KeepOutZone{Pose2{0.0, 0.0, 0.0}, 0.0, 1.0});
  EXPECT_EQ(VehicleDetector::Create(bad).status().code(), absl::StatusCode::kInvalidArgument);
}

// The floor's outside as keep-out zones: every point beyond a wall or a corner (within the zones' depth) lies in
// exactly one or two of them, no point on the floor in any.
TEST(VehicleDetectorTest, TheZonesOutsideTheFloorCoverEverythingBeyondItsEdgesAndNothingOnIt) {
  const Eigen::Vector2d floor_min(0.0, 0.0);
  const Eigen::Vector2d floor_max(24.8, 17.8);
  const std::vector<KeepOutZone> zones = KeepOutZonesOutsideFloor(floor_min, floor_max);
  const auto zones_holding = [&zones](const Eigen::Vector2d& point) {
    int holding = 0;
    for (const KeepOutZone& zone : zones) {
      if (InsideRectangle(zone.center_map, 0.5 * zone.length_m, 0.5 * zone.width_m, point)) ++holding;
    }
    return holding;
  };
  for (const Eigen::Vector2d& on_floor :
       {Eigen::Vector2d(0.05, 0.05), Eigen::Vector2d(12.4, 8.9), Eigen::Vector2d(24.75, 17.75),
        Eigen::Vector2d(0.05, 17.75), Eigen::Vector2d(24.75, 0.05)}) {
    EXPECT_EQ(zones_holding(on_floor), 0) << on_floor.transpose();
  }
  for (const Eigen::Vector2d& outside :
       {Eigen::Vector2d(-0.1, 8.0), Eigen::Vector2d(25.2, 13.1), Eigen::Vector2d(10.8, 18.3),
        Eigen::Vector2d(12.0, -0.3), Eigen::Vector2d(-2.0, -2.0), Eigen::Vector2d(30.0, 20.0),
        Eigen::Vector2d(24.8 + kOutsideFloorDepthM - 0.1, 17.8 + kOutsideFloorDepthM - 0.1)}) {
    EXPECT_GE(zones_holding(outside), 1) << outside.transpose();
  }
}

// A truck driving 0.2 m from a wall: clustering joins it to the wall into one object too large to be fitted,
// unless the detector knows the floor and leaves the wall's returns out (the floor edge margin is 0.15 m).
TEST(VehicleDetectorTest, ATruckAlongAWallIsFoundOnlyWhenTheFloorIsKnown) {
  constexpr double kWallFaceY = 0.0;
  int scans_found_with_floor = 0;
  int scans_found_without = 0;
  for (const bool floor_known : {true, false}) {
    DetectorOptions options = WarehouseForkliftOptions();
    if (floor_known) options.floor = FloorRectangle{Eigen::Vector2d(-40.0, kWallFaceY), Eigen::Vector2d(40.0, 40.0)};
    auto detector = MakeDetector(options);
    MovingBox wall;
    wall.box = SyntheticBox{Pose2{0.0, kWallFaceY - 0.1, 0.0}, 60.0, 0.2, 4.0, 0.0};
    MovingBox truck;
    truck.box = SyntheticBox{Pose2{-2.0, kWallFaceY + 0.7, 0.0}, 1.8, 1.0, 2.0, 0.0};
    truck.velocity_mps = Eigen::Vector2d(1.5, 0.0);
    const auto results = RunScans(detector.get(), {wall, truck}, 10, Pose2{0.0, 6.0, 0.0}, Eigen::Vector2d::Zero(), 31);
    ASSERT_EQ(results.size(), 10u);
    int scans_found = 0;
    for (size_t k = 0; k < results.size(); ++k) {
      const Eigen::Vector2d truth(-2.0 + 1.5 * kScanPeriodS * static_cast<double>(k), kWallFaceY + 0.7);
      for (const DynamicVehicle& vehicle : results[k].vehicles) {
        if ((Eigen::Vector2d(vehicle.pose_map.x_m, vehicle.pose_map.y_m) - truth).norm() < 1.0) ++scans_found;
      }
    }
    (floor_known ? scans_found_with_floor : scans_found_without) = scans_found;
  }
  EXPECT_GE(scans_found_with_floor, 5) << "of 10 scans, the first three needed for a report";
  EXPECT_LE(3 * scans_found_without, scans_found_with_floor) << scans_found_without << " without the floor";
}

TEST(VehicleDetectorTest, AFloorRectangleThatIsNoRectangleIsRefused) {
  DetectorOptions options = WarehouseForkliftOptions();
  options.floor = FloorRectangle{Eigen::Vector2d(10.0, 0.0), Eigen::Vector2d(5.0, 20.0)};
  const absl::StatusOr<std::unique_ptr<VehicleDetector>> detector = VehicleDetector::Create(options);
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(detector.status().message(), ::testing::HasSubstr("floor"));
}

TEST(VehicleDetectorTest, OriginalVirtualScanLosesAVehicleHiddenBehindALowerObject) {
  DetectorOptions options = RoadCarOptions();
  options.virtual_scan.type = VirtualScanType::kOriginal;
  auto detector = MakeDetector(options);
  const auto results = RunScans(detector.get(), CarBehindLowWall(), 4, Pose2{}, Eigen::Vector2d::Zero(), 51);
  ASSERT_EQ(results.size(), 4u);
  for (const DetectionResult& result : results) EXPECT_TRUE(result.vehicles.empty());
}

TEST(VehicleDetectorTest, OriginalVirtualScanStillFindsAnUnoccludedMovingCar) {
  DetectorOptions options = RoadCarOptions();
  options.virtual_scan.type = VirtualScanType::kOriginal;
  auto detector = MakeDetector(options);
  MovingBox car;
  car.box.pose_map = Pose2{14.0, 5.0, 0.3};
  car.velocity_mps = Eigen::Vector2d(8.0 * std::cos(0.3), 8.0 * std::sin(0.3));
  const auto results = RunScans(detector.get(), {car}, 4, Pose2{}, Eigen::Vector2d::Zero(), 61);
  ASSERT_EQ(results.back().vehicles.size(), 1u);
  EXPECT_LT((results.back().vehicles[0].velocity_map_mps - car.velocity_mps).norm(), 1.5)
      << "the ray model sees only 0.5-degree segments";
}

TEST(VehicleDetectorTest, RejectsBadScansWithInvalidArgumentAndKeepsRunning) {
  auto detector = MakeDetector(RoadCarOptions());
  PointCloud empty;
  EXPECT_EQ(detector->ProcessScan(empty, Pose2{}, 1.0).status().code(), absl::StatusCode::kInvalidArgument);

  SyntheticScene scene;
  scene.boxes.push_back(SyntheticBox{});
  scene.boxes[0].pose_map = Pose2{10.0, 0.0, 0.0};
  PointCloud good = SimulateScan(scene, Pose2{}, {LidarSpec()}, 3);
  PointCloud with_nan = good;
  with_nan.points[17].y = std::numeric_limits<float>::quiet_NaN();
  const auto nan_status = detector->ProcessScan(with_nan, Pose2{}, 1.0).status();
  EXPECT_EQ(nan_status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(nan_status.message().find("point 17"), std::string::npos) << nan_status;

  PointCloud far = good;
  far.points[3].x = 1e7f;
  EXPECT_EQ(detector->ProcessScan(far, Pose2{}, 1.0).status().code(), absl::StatusCode::kInvalidArgument);

  EXPECT_EQ(detector->ProcessScan(good, Pose2{std::nan(""), 0.0, 0.0}, 1.0).status().code(),
            absl::StatusCode::kInvalidArgument);

  const auto lost_status = detector->ProcessScan(good, Pose2{5e8, 0.0, 0.0}, 1.0).status();
  EXPECT_EQ(lost_status.code(), absl::StatusCode::kInvalidArgument) << "a localisation glitch";
  EXPECT_NE(lost_status.message().find("map_from_vehicle"), std::string::npos) << lost_status;

  ASSERT_TRUE(detector->ProcessScan(good, Pose2{}, 1.0).ok());
  EXPECT_EQ(detector->ProcessScan(good, Pose2{}, 1.0).status().code(), absl::StatusCode::kInvalidArgument)
      << "a repeated stamp";
  EXPECT_TRUE(detector->ProcessScan(good, Pose2{}, 1.1).ok());
}

// A pose that jumps by more than the virtual scan reaches between two scans (a relocalisation) leaves the
// reference's bins out of range for every new bin: the differencing finds nothing, and nothing crashes. A
// jump of 9e6 m put bin centres about 4.5e7 bins away; one of 5e8 m, before the pose bound, past INT_MAX.
TEST(VehicleDetectorTest, APoseThatJumpsFarBetweenScansGivesNoVehicleAndNoCrash) {
  auto detector = MakeDetector(WarehouseForkliftOptions());
  SyntheticScene scene;
  scene.boxes.push_back(SyntheticBox{Pose2{6.0, 0.0, 0.0}, 2.4, 1.1, 2.0, 0.0});
  const PointCloud scan = SimulateScan(scene, Pose2{}, {LidarSpec()}, 5);
  for (int k = 0; k < 4; ++k) {
    const Pose2 ego{k < 2 ? 0.0 : 9e6, 0.0, 0.0};
    absl::StatusOr<DetectionResult> result = detector->ProcessScan(scan, ego, 1.0 + 0.3 * k);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_TRUE(result->vehicles.empty());
  }
}

// A field of pillars all around the vehicle, all moving at 1.5 m/s, makes more dynamic candidates than the
// detector fits in one scan: it fits the first 64 and counts the rest, so a scan's work stays bounded.
TEST(VehicleDetectorTest, FitsAtMostSixtyFourCandidatesPerScan) {
  auto detector = MakeDetector(WarehouseForkliftOptions());
  std::vector<MovingBox> pillars;
  for (int row = -7; row <= 7; ++row) {
    for (int column = -7; column <= 7; ++column) {
      if (std::abs(row) < 2 && std::abs(column) < 2) continue;
      pillars.push_back({SyntheticBox{Pose2{1.4 * row, 1.4 * column, 0.0}, 0.5, 0.5, 1.5, 0.0},
                         Eigen::Vector2d(1.5, 0.0)});
    }
  }
  const std::vector<DetectionResult> results =
      RunScans(detector.get(), pillars, 4, Pose2{}, Eigen::Vector2d::Zero(), 61);
  ASSERT_EQ(results.size(), 4u);
  int most_fits = 0;
  int left_unfitted = 0;
  for (const DetectionResult& result : results) {
    most_fits = std::max(most_fits, result.statistics.candidate_fits);
    left_unfitted += result.statistics.candidates_over_fit_limit;
  }
  EXPECT_EQ(most_fits, 64);
  EXPECT_GT(left_unfitted, 0);
}

TEST(VehicleDetectorTest, RejectsScansWithMorePointsThanTheLimit) {
  DetectorOptions options = RoadCarOptions();
  options.max_points_per_scan = 1000;
  auto detector = MakeDetector(options);
  PointCloud big;
  big.points.resize(1001, CloudPoint{1.0f, 2.0f, 0.5f, 0.0f});
  EXPECT_EQ(detector->ProcessScan(big, Pose2{}, 1.0).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(VehicleDetectorTest, RejectsAbsurdVehicleSizesAtCreation) {
  DetectorOptions options = RoadCarOptions();
  options.model.length_m = 0.0;
  EXPECT_EQ(VehicleDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options.model.length_m = 120.0;
  EXPECT_EQ(VehicleDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = RoadCarOptions();
  options.model.width_m = std::nan("");
  EXPECT_EQ(VehicleDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = RoadCarOptions();
  options.virtual_scan.num_bins = 0;
  EXPECT_EQ(VehicleDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = WarehouseForkliftOptions();
  options.differencing.lidar_height_m = -2.05;
  const absl::Status below_the_floor = VehicleDetector::Create(options).status();
  EXPECT_EQ(below_the_floor.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(below_the_floor.message().find("differencing.lidar_height_m"), std::string::npos) << below_the_floor;
}

}  // namespace
}  // namespace rackscan::vehicle_detection
