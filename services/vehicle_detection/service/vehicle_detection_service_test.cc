#include "services/vehicle_detection/service/vehicle_detection_service.h"

#include <cstring>
#include <fstream>
#include <limits>

#include "common/cloud_codec.h"
#include "common/proto_geometry.h"
#include "common/testing/temp_dir.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/vehicle_detection/synthetic_scan.h"

namespace rackscan::vehicle_detection {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kScanPeriodNs = 100000000;

// A truck of the warehouse preset's size (1.8 x 1.0 m) driving at 2 m/s along y, 8 m ahead.
v1::Frame ScanFrame(int k) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, -2.0 + 0.2 * k, M_PI / 2}, 1.8, 1.0, 2.1, 0.0});
  testing::LidarSpec lidar;
  lidar.rings = 16;
  lidar.columns = 512;
  v1::Frame frame;
  frame.set_vehicle_id("agv-1");
  frame.set_stamp_ns((k + 1) * kScanPeriodNs);
  *frame.mutable_pose()->mutable_pose() = rackscan::ToProto(Rigid3::Identity(), "map", "base_link");
  *frame.mutable_cloud() = EncodeCloud(testing::SimulateScan(scene, Pose2{}, {lidar}, 7 + k)).value();
  return frame;
}

std::unique_ptr<VehicleDetectionService> MakeService() {
  v1::VehicleDetectionOptions options;
  options.set_disable_sensing(true);
  absl::StatusOr<v1::VehicleDetectionOptions> resolved = ResolveServiceOptions(options);
  EXPECT_TRUE(resolved.ok()) << resolved.status();
  auto service = VehicleDetectionService::Create(*resolved);
  EXPECT_TRUE(service.ok()) << service.status();
  return std::move(*service);
}

TEST(VehicleDetectionServiceTest, ResolvesDefaultsToTheWarehousePresetAndImprovedScan) {
  absl::StatusOr<v1::VehicleDetectionOptions> options = ResolveServiceOptions({});
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->preset(), "warehouse");
  EXPECT_EQ(options->virtual_scan(), "improved");
  EXPECT_EQ(options->sensing_address(), "127.0.0.1:50051");
  absl::StatusOr<DetectorOptions> detector = ToDetectorOptions(*options);
  ASSERT_TRUE(detector.ok());
  EXPECT_DOUBLE_EQ(detector->model.length_m, WarehouseForkliftOptions().model.length_m);
  // Until 2026-12-25 an address that is no host:port started the service, which retried it forever.
  v1::VehicleDetectionOptions bad;
  bad.set_sensing_address("not an address");
  EXPECT_THAT(std::string(ResolveServiceOptions(bad).status().message()),
              ::testing::HasSubstr("sensing_address: 'not an address'"));
  // The error names the option set, not only the detector field it fills (until 2026-12-25 only the latter).
  v1::VehicleDetectionOptions negative;
  negative.set_vehicle_length_m(-1);
  EXPECT_THAT(std::string(ResolveServiceOptions(negative).status().message()),
              ::testing::StartsWith("vehicle_length_m: "));
}

TEST(VehicleDetectionServiceTest, ALayoutsRacksBecomeKeepOutZonesAndABadLayoutIsAClearError) {
  const rackscan::testing::ScopedTempDir dir("vehicle_detection_service_test");
  const std::string layout_path = dir.File("vdet_layout.json");
  std::ofstream(layout_path) << R"({"format": "rackscan.warehouse_layout.v1", "frame": "map",
      "racks": [{"rack": 1, "front_aisle": 1, "back_aisle": 2,
                 "footprint": {"center_m": [10, 3, 2.4], "size_m": [10.8, 1.1, 4.8], "yaw_rad": 0.1}}],
      "locations": [{"location_code": "A01-R01-L1-B01", "aisle": 1, "rack": 1, "level": 1, "bin": 1,
                     "volume": {"center_m": [5.95, 3, 0.8], "size_m": [2.7, 1.1, 1.5], "yaw_rad": 0}}]})";
  v1::VehicleDetectionOptions options;
  options.set_layout_path(layout_path);
  absl::StatusOr<DetectorOptions> detector = ToDetectorOptions(options);
  ASSERT_TRUE(detector.ok()) << detector.status();
  ASSERT_EQ(detector->keep_out_zones.size(), 1u);
  EXPECT_DOUBLE_EQ(detector->keep_out_zones[0].center_map.x_m, 10.0);
  EXPECT_DOUBLE_EQ(detector->keep_out_zones[0].center_map.yaw_rad, 0.1);
  EXPECT_DOUBLE_EQ(detector->keep_out_zones[0].length_m, 10.8);
  EXPECT_DOUBLE_EQ(detector->keep_out_zones[0].width_m, 1.1);
  EXPECT_FALSE(detector->floor.has_value());  // this layout has no floor rectangle

  // With the floor rectangle (the simulator's layout has it) its outside is kept out too, four zones more, and
  // so is the building's column: one more.
  const std::string floored_path = dir.File("vdet_floored_layout.json");
  std::ofstream(floored_path) << R"({"format": "rackscan.warehouse_layout.v1", "frame": "map",
      "floor": {"min_m": [0, 0], "max_m": [24.8, 17.8]},
      "columns": [{"center_m": [12.4, 17.0, 4.0], "size_m": [0.5, 0.5, 8.0], "yaw_rad": 0}],
      "racks": [{"rack": 1, "front_aisle": 1, "back_aisle": 2,
                 "footprint": {"center_m": [10, 3, 2.4], "size_m": [10.8, 1.1, 4.8], "yaw_rad": 0.1}}],
      "locations": [{"location_code": "A01-R01-L1-B01", "aisle": 1, "rack": 1, "level": 1, "bin": 1,
                     "volume": {"center_m": [5.95, 3, 0.8], "size_m": [2.7, 1.1, 1.5], "yaw_rad": 0}}]})";
  options.set_layout_path(floored_path);
  absl::StatusOr<DetectorOptions> floored = ToDetectorOptions(options);
  ASSERT_TRUE(floored.ok()) << floored.status();
  ASSERT_EQ(floored->keep_out_zones.size(), 6u);
  EXPECT_DOUBLE_EQ(floored->keep_out_zones[1].center_map.x_m, 12.4);  // after the rack
  EXPECT_DOUBLE_EQ(floored->keep_out_zones[1].length_m, 0.5);
  ASSERT_TRUE(floored->floor.has_value());  // and the walls' returns are left out of the objects
  EXPECT_EQ(floored->floor->min_m, Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(floored->floor->max_m, Eigen::Vector2d(24.8, 17.8));

  options.set_layout_path(dir.File("no_such_layout.json"));
  EXPECT_EQ(ToDetectorOptions(options).status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(ResolveServiceOptions(options).status().message(), HasSubstr("no_such_layout.json"));
  const std::string garbage_path = dir.File("vdet_garbage.json");
  std::ofstream(garbage_path) << "{ not json";
  options.set_layout_path(garbage_path);
  EXPECT_EQ(ToDetectorOptions(options).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(VehicleDetectionServiceTest, RejectsUnknownPresetsAndAbsurdVehicleSizesNamingTheField) {
  v1::VehicleDetectionOptions options;
  options.set_preset("boat");
  EXPECT_THAT(ResolveServiceOptions(options).status().message(), HasSubstr("preset"));
  options.set_preset("road");
  options.set_virtual_scan("sideways");
  EXPECT_THAT(ResolveServiceOptions(options).status().message(), HasSubstr("virtual_scan"));
  options.set_virtual_scan("original");
  options.set_vehicle_length_m(500.0);
  EXPECT_EQ(ResolveServiceOptions(options).status().code(), absl::StatusCode::kInvalidArgument);
  options.clear_vehicle_length_m();
  options.set_lidar_height_m(-1.0);
  const absl::Status below_the_floor = ResolveServiceOptions(options).status();
  EXPECT_EQ(below_the_floor.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(below_the_floor.message(), HasSubstr("lidar_height_m"));
  options.clear_lidar_height_m();
  options.set_slow_difference_interval_s(-1.0);
  const absl::Status before_the_scan = ResolveServiceOptions(options).status();
  EXPECT_EQ(before_the_scan.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(before_the_scan.message(), HasSubstr("slow_difference_interval_s"));
}

TEST(VehicleDetectionServiceTest, TheSlowDifferencingIntervalOverridesThePresetsAndZeroTurnsItOff) {
  v1::VehicleDetectionOptions options;
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->motion.slow_difference_interval_s,
                   WarehouseForkliftOptions().motion.slow_difference_interval_s);
  options.set_slow_difference_interval_s(0.0);
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->motion.slow_difference_interval_s, 0.0);
  options.clear_slow_difference_interval_s();
  options.set_preset("road");
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->motion.slow_difference_interval_s, 0.0);
}

TEST(VehicleDetectionServiceTest, TheLidarHeightOverridesThePresetsAndZeroTurnsTheBlindZoneTestOff) {
  v1::VehicleDetectionOptions options;
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->differencing.lidar_height_m,
                   WarehouseForkliftOptions().differencing.lidar_height_m);
  options.set_lidar_height_m(1.73);
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->differencing.lidar_height_m, 1.73);
  options.set_lidar_height_m(0.0);
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->differencing.lidar_height_m, 0.0);
  options.clear_lidar_height_m();
  options.set_preset("road");
  EXPECT_DOUBLE_EQ(ToDetectorOptions(options)->differencing.lidar_height_m, 0.0);
}

TEST(VehicleDetectionServiceTest, DetectOnceReturnsOneResponsePerScanAndFindsTheMovingForklift) {
  auto service = MakeService();
  v1::DetectOnceRequest request;
  for (int k = 0; k < 6; ++k) *request.add_scans() = ScanFrame(k);
  v1::DetectOnceResponse response;
  const grpc::Status status = service->DetectOnce(nullptr, &request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.per_scan_size(), 6);
  EXPECT_EQ(response.per_scan(0).vehicles_size(), 0);
  EXPECT_EQ(response.per_scan(5).stamp_ns(), 6 * kScanPeriodNs);
  ASSERT_EQ(response.per_scan(5).vehicles_size(), 1);
  EXPECT_NEAR(response.per_scan(5).vehicles(0).velocity_mps().y(), 2.0, 0.4);
}

TEST(VehicleDetectionServiceTest, DetectOnceRejectsNanPointsMissingPosesAndTooManyScans) {
  auto service = MakeService();
  v1::DetectOnceResponse response;

  v1::DetectOnceRequest nan_request;
  *nan_request.add_scans() = ScanFrame(0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_request.mutable_scans(0)->mutable_cloud()->mutable_data()->data(), &nan, sizeof(nan));
  grpc::Status status = service->DetectOnce(nullptr, &nan_request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("scans[0].cloud"));

  v1::DetectOnceRequest no_pose;
  *no_pose.add_scans() = ScanFrame(0);
  no_pose.mutable_scans(0)->clear_pose();
  status = service->DetectOnce(nullptr, &no_pose, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("no pose"));

  v1::DetectOnceRequest too_many;
  const v1::Frame frame = ScanFrame(0);
  for (int k = 0; k <= kMaxDetectOnceScans; ++k) *too_many.add_scans() = frame;
  status = service->DetectOnce(nullptr, &too_many, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);

  v1::DetectOnceRequest repeated_stamp;
  *repeated_stamp.add_scans() = frame;
  *repeated_stamp.add_scans() = frame;
  status = service->DetectOnce(nullptr, &repeated_stamp, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("scans[1]"));
}

// agv-2's scan has the stamp of agv-1's last one: its own detector takes it, where one detector shared by both
// would refuse it as a repeated stamp (an earlier stamp would not tell them apart, it restarts a detector).
TEST(VehicleDetectionServiceTest, OnFrameRunsOneDetectorPerVehicleAndSkipsBadFrames) {
  auto service = MakeService();
  service->OnFrame(ScanFrame(0));
  service->OnFrame(ScanFrame(1));
  EXPECT_EQ(service->frames_processed(), 2u);
  v1::Frame other = ScanFrame(1);
  other.set_vehicle_id("agv-2");
  service->OnFrame(other);
  EXPECT_EQ(service->frames_processed(), 3u);
  EXPECT_EQ(service->frames_rejected(), 0u) << "agv-2's scan was taken for a repeat of agv-1's";
  v1::Frame bad = ScanFrame(2);
  bad.clear_pose();
  service->OnFrame(bad);
  EXPECT_EQ(service->frames_processed(), 3u);
  EXPECT_EQ(service->frames_rejected(), 1u);
}

// A source that restarts its clock (sensing restarted, a replay without restamping) is detected on at once
// from its new stamps; before, every scan was refused until the stamps passed the old ones. A repeated stamp
// is still refused.
TEST(VehicleDetectionServiceTest, OnFrameStartsAfreshWhenAVehiclesStampsGoBackInTime) {
  auto service = MakeService();
  for (int k = 5; k < 8; ++k) service->OnFrame(ScanFrame(k));
  service->OnFrame(ScanFrame(7));
  EXPECT_EQ(service->frames_processed(), 3u);
  EXPECT_EQ(service->frames_rejected(), 1u) << "a repeated stamp";
  for (int k = 0; k < 3; ++k) service->OnFrame(ScanFrame(k));
  EXPECT_EQ(service->frames_processed(), 6u);
  EXPECT_EQ(service->frames_rejected(), 1u);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
