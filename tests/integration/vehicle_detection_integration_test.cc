// rackscan-vehicle-detection as a real binary on loopback: DetectOnce on synthetic scans finds the moving
// forklift, bad scans give INVALID_ARGUMENT while the service keeps answering, a stream is refused while sensing
// is disabled, and with rackscan-sensing and rackscan-sim running StreamDynamicVehicles("agv-1") yields one
// response per processed scan.

#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "common/cloud_codec.h"
#include "common/proto_geometry.h"
#include "rackscan/v1/vehicle_detection.grpc.pb.h"
#include "services/vehicle_detection/synthetic_scan.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::HasSubstr;
using vehicle_detection::testing::LidarSpec;
using vehicle_detection::testing::SimulateScan;
using vehicle_detection::testing::SyntheticBox;
using vehicle_detection::testing::SyntheticScene;

constexpr double kScanPeriodS = 0.1;
constexpr int64_t kNanosecondsPerSecond = 1000000000;

// A forklift of 2.4 x 1.1 m (larger than the warehouse preset's 1.8 x 1.0 m model) driving at 2 m/s along y past a
// parked AGV, seen by one 32 x 512 lidar.
v1::Frame ForkliftScan(int k) {
  SyntheticScene scene;
  const double t = k * kScanPeriodS;
  scene.boxes.push_back(SyntheticBox{Pose2{9.0, -3.0 + 2.0 * t, M_PI / 2}, 2.4, 1.1, 2.1, 0.0});
  scene.boxes.push_back(SyntheticBox{Pose2{-6.0, 4.0, 0.0}, 1.2, 1.2, 1.0, 0.0});  // A static pallet.
  LidarSpec lidar;
  lidar.rings = 32;
  lidar.columns = 512;
  const Pose2 ego{0.0, 0.0, 0.0};
  const PointCloud cloud = SimulateScan(scene, ego, {lidar}, 100 + k);
  v1::Frame frame;
  frame.set_vehicle_id("agv-1");
  frame.set_sequence(k + 1);
  frame.set_stamp_ns(static_cast<int64_t>((100.0 + t) * kNanosecondsPerSecond));
  frame.mutable_pose()->set_stamp_ns(frame.stamp_ns());
  Rigid3 map_from_vehicle = Rigid3::Identity();
  *frame.mutable_pose()->mutable_pose() = ToProto(map_from_vehicle, "map", "base_link");
  *frame.mutable_cloud() = EncodeCloud(cloud).value();
  return frame;
}

class VehicleDetectionIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = MakeTempDir("vehicle_detection"); }

  ServerPorts Start(const std::string& binary, const std::string& name, const std::string& config_text) {
    const std::string ports_file = dir_ + "/" + name + ".ports";
    const std::string config = dir_ + "/" + name + ".pbtxt";
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" metrics_address: \"127.0.0.1:0\" "
                          << "shutdown_grace_s: 2 ports_file: \"" << ports_file << "\" }\n"
                          << config_text;
    auto child = ChildProcess::Start(BinaryPath(binary), {"--config", config}, dir_ + "/" + name + ".log");
    EXPECT_TRUE(child.ok()) << child.status();
    children_.push_back(std::move(*child));
    auto ports = WaitForPortsFile(ports_file, std::chrono::seconds(20));
    EXPECT_TRUE(ports.ok()) << ports.status();
    return ports.ok() ? *ports : ServerPorts();
  }

  std::unique_ptr<v1::VehicleDetectionService::Stub> Connect(const ServerPorts& ports) {
    return v1::VehicleDetectionService::NewStub(
        grpc::CreateChannel(ports.grpc_address, grpc::InsecureChannelCredentials()));
  }

  std::string dir_;
  std::vector<ChildProcess> children_;
};

TEST_F(VehicleDetectionIntegrationTest, DetectOnceFindsTheMovingForkliftAndRejectsBadScans) {
  const ServerPorts ports = Start("rackscan-vehicle-detection", "vdet", "disable_sensing: true\n");
  auto stub = Connect(ports);

  v1::DetectOnceRequest request;
  constexpr int kScans = 6;
  for (int k = 0; k < kScans; ++k) *request.add_scans() = ForkliftScan(k);
  v1::DetectOnceResponse response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  const grpc::Status status = stub->DetectOnce(&context, request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.per_scan_size(), kScans);
  EXPECT_EQ(response.per_scan(0).vehicles_size(), 0) << "a vehicle needs three scans";
  const v1::StreamDynamicVehiclesResponse& last = response.per_scan(kScans - 1);
  EXPECT_EQ(last.vehicle_id(), "agv-1");
  EXPECT_EQ(last.stamp_ns(), request.scans(kScans - 1).stamp_ns());
  ASSERT_EQ(last.vehicles_size(), 1);
  const v1::DynamicVehicle& forklift = last.vehicles(0);
  const double truth_y = -3.0 + 2.0 * (kScans - 1) * kScanPeriodS;
  EXPECT_NEAR(forklift.pose().x_m(), 9.0, 0.3);
  EXPECT_NEAR(forklift.pose().y_m(), truth_y, 0.3);
  EXPECT_EQ(forklift.pose().frame(), "map");
  EXPECT_NEAR(forklift.velocity_mps().y(), 2.0, 0.4);
  EXPECT_NEAR(forklift.velocity_mps().x(), 0.0, 0.4);
  EXPECT_DOUBLE_EQ(forklift.length_m(), 1.8) << "the reported size is the model's";
  EXPECT_GT(forklift.track_id(), 0u);
  EXPECT_GT(forklift.confidence(), 0.0);

  // A NaN point.
  v1::DetectOnceRequest nan_request;
  *nan_request.add_scans() = ForkliftScan(0);
  *nan_request.add_scans() = ForkliftScan(1);
  {
    std::string* bytes = nan_request.mutable_scans(1)->mutable_cloud()->mutable_data();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(bytes->data(), &nan, sizeof(nan));
  }
  grpc::ClientContext nan_context;
  v1::DetectOnceResponse nan_response;
  const grpc::Status nan_status = stub->DetectOnce(&nan_context, nan_request, &nan_response);
  EXPECT_EQ(nan_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(nan_status.error_message(), HasSubstr("scans[1]"));

  // Missing pose, an empty cloud, too many scans.
  v1::DetectOnceRequest no_pose;
  *no_pose.add_scans() = ForkliftScan(0);
  no_pose.mutable_scans(0)->clear_pose();
  grpc::ClientContext no_pose_context;
  const grpc::Status no_pose_status = stub->DetectOnce(&no_pose_context, no_pose, &nan_response);
  EXPECT_EQ(no_pose_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(no_pose_status.error_message(), HasSubstr("pose"));

  v1::DetectOnceRequest empty;
  *empty.add_scans() = ForkliftScan(0);
  empty.mutable_scans(0)->clear_cloud();
  grpc::ClientContext empty_context;
  const grpc::Status empty_status = stub->DetectOnce(&empty_context, empty, &nan_response);
  EXPECT_EQ(empty_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(empty_status.error_message(), HasSubstr("no lidar points"));

  v1::DetectOnceRequest too_many;
  const v1::Frame one = ForkliftScan(0);
  for (int k = 0; k < 65; ++k) *too_many.add_scans() = one;
  grpc::ClientContext too_many_context;
  const grpc::Status too_many_status = stub->DetectOnce(&too_many_context, too_many, &nan_response);
  EXPECT_EQ(too_many_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(too_many_status.error_message(), HasSubstr("at most 64"));

  // No scans at all: nothing to detect on, which the caller is told rather than given an empty answer.
  v1::DetectOnceRequest no_scans;
  grpc::ClientContext no_scans_context;
  v1::DetectOnceResponse no_scans_response;
  const grpc::Status no_scans_status = stub->DetectOnce(&no_scans_context, no_scans, &no_scans_response);
  EXPECT_EQ(no_scans_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(no_scans_status.error_message(), HasSubstr("at least one frame with cloud and pose is required"));
  EXPECT_EQ(no_scans_response.per_scan_size(), 0);

  // This server runs with disable_sensing: true, so a stream of a (well-formed) vehicle's detections could never
  // deliver anything: it is refused at once, saying why, instead of staying open and silent.
  grpc::ClientContext stream_context;
  stream_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::StreamDynamicVehiclesRequest stream_request;
  stream_request.set_vehicle_id("agv-1");
  auto stream = stub->StreamDynamicVehicles(&stream_context, stream_request);
  v1::StreamDynamicVehiclesResponse streamed;
  EXPECT_FALSE(stream->Read(&streamed));
  const grpc::Status stream_status = stream->Finish();
  EXPECT_EQ(stream_status.error_code(), grpc::FAILED_PRECONDITION);
  EXPECT_THAT(stream_status.error_message(), HasSubstr("disable_sensing: true; only DetectOnce is available"));

  // Still serving after the bad requests.
  v1::DetectOnceRequest good;
  *good.add_scans() = ForkliftScan(0);
  grpc::ClientContext good_context;
  v1::DetectOnceResponse good_response;
  const grpc::Status good_status = stub->DetectOnce(&good_context, good, &good_response);
  EXPECT_TRUE(good_status.ok()) << good_status.error_message();
  EXPECT_EQ(good_response.per_scan_size(), 1);

  children_.back().Signal(SIGTERM);
  EXPECT_EQ(children_.back().WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

TEST_F(VehicleDetectionIntegrationTest, StreamsDynamicVehiclesForASimulatedAgv) {
  const ServerPorts sensing = Start("rackscan-sensing", "sensing", "");
  const ServerPorts vdet =
      Start("rackscan-vehicle-detection", "vdet", "sensing_address: \"" + sensing.grpc_address + "\"\n");
  auto sim = ChildProcess::Start(BinaryPath("rackscan-sim"),
                                 {"--sensing", sensing.grpc_address, "--route", "--speed_factor", "1", "--warehouse",
                                  "small", "--seed", "7"},
                                 dir_ + "/sim.log");
  ASSERT_TRUE(sim.ok()) << sim.status();
  children_.push_back(std::move(*sim));

  auto stub = Connect(vdet);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  v1::StreamDynamicVehiclesRequest request;
  request.set_vehicle_id("agv-1");
  auto reader = stub->StreamDynamicVehicles(&context, request);
  v1::StreamDynamicVehiclesResponse response;
  // At least kWanted responses, and on until one has a vehicle, so that the checks of a vehicle always run (on
  // seed 7 vehicles were reported from the fifth response on, 2026-12-25; before that day a run in which no
  // vehicle was reported passed without checking one).
  constexpr int kWanted = 3;
  int received = 0;
  int vehicles = 0;
  int64_t last_stamp = std::numeric_limits<int64_t>::min();
  while ((received < kWanted || vehicles == 0) && reader->Read(&response)) {
    EXPECT_EQ(response.vehicle_id(), "agv-1");
    EXPECT_GT(response.stamp_ns(), last_stamp);
    last_stamp = response.stamp_ns();
    for (const v1::DynamicVehicle& vehicle : response.vehicles()) {
      EXPECT_TRUE(std::isfinite(vehicle.pose().x_m()));
      EXPECT_GT(vehicle.track_id(), 0u);
      ++vehicles;
    }
    ++received;
  }
  EXPECT_GE(received, kWanted);
  EXPECT_GT(vehicles, 0) << "no vehicle around agv-1 in " << received << " responses";
  context.TryCancel();
  reader->Finish();

  // A bad vehicle id is INVALID_ARGUMENT.
  grpc::ClientContext bad_context;
  bad_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  request.set_vehicle_id("AGV 1");
  auto bad_reader = stub->StreamDynamicVehicles(&bad_context, request);
  EXPECT_FALSE(bad_reader->Read(&response));
  const grpc::Status bad_status = bad_reader->Finish();
  EXPECT_EQ(bad_status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(bad_status.error_message(), HasSubstr("vehicle id 'AGV 1' must be 1..63 lowercase letters"));

  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    it->Signal(SIGTERM);
    EXPECT_EQ(it->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  }
}

}  // namespace
}  // namespace rackscan::testing
