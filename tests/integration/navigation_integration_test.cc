// rackscan-navigation as a real binary driving rackscan-sim through rackscan-sensing on loopback: a manual move
// is planned, EXPLORE moves the vehicle, and Stop wins within a control cycle. And navigation follows vehicle
// detection's stream of every vehicle at once.

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "rackscan/v1/vehicle_detection.grpc.pb.h"
#include "tests/integration/command_stream_vehicle.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

auto In(int seconds) { return std::chrono::system_clock::now() + std::chrono::seconds(seconds); }

// An unknown obstacle source stops the binary at start with exit code 2, naming the option and its values.
TEST(NavigationIntegrationTest, AnUnknownObstacleSourceIsABadOption) {
  const std::string dir = MakeTempDir("navigation_bad");
  const std::string config = dir + "/navigation.pbtxt";
  std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" }\nobstacles: \"sonar\"\n";
  auto navigation = ChildProcess::Start(BinaryPath("rackscan-navigation"), {"--config", config}, dir + "/navigation.log");
  ASSERT_TRUE(navigation.ok());
  EXPECT_EQ(navigation->WaitForExit(std::chrono::seconds(20)), std::optional<int>(2));
  std::ifstream log_file(dir + "/navigation.log");
  const std::string log((std::istreambuf_iterator<char>(log_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("obstacles: 'sonar' is not one of remembered, latest_scan"), std::string::npos) << log;
}

// Until 2026-12-25 an address that is no host:port started the service, which then retried it forever.
TEST(NavigationIntegrationTest, AnAddressThatIsNoHostPortIsABadOption) {
  const std::string dir = MakeTempDir("navigation_bad");
  const std::string config = dir + "/navigation.pbtxt";
  std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" }\nsensing_address: \"not an address\"\n";
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-navigation"), {"--config", config}, &output), 2) << output;
  EXPECT_THAT(output, ::testing::HasSubstr("sensing_address: 'not an address' must be host:port"));
}

TEST(NavigationIntegrationTest, AFleetLimitOutOfRangeIsABadOption) {
  const std::string dir = MakeTempDir("navigation_bad");
  for (const auto& [line, expected] :
       {std::pair<std::string, std::string>{"max_vehicles: 5000", "max_vehicles: 5000 is over the limit of 4096"},
        {"forget_silent_vehicle_after_s: -1", "forget_silent_vehicle_after_s: must be in (0, 86400] s"}}) {
    const std::string config = dir + "/navigation.pbtxt";
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" }\n" << line << "\n";
    std::string output;
    EXPECT_EQ(RunCommand(BinaryPath("rackscan-navigation"), {"--config", config}, &output), 2) << output;
    EXPECT_THAT(output, ::testing::HasSubstr(expected));
  }
}

TEST(NavigationIntegrationTest, MovesExploresAndStops) {
  const std::string dir = MakeTempDir("navigation");
  auto sensing = ChildProcess::Start(BinaryPath("rackscan-sensing"),
                                     {"--listen", "127.0.0.1:0", "--ports_file", dir + "/sensing.ports"},
                                     dir + "/sensing.log");
  ASSERT_TRUE(sensing.ok());
  auto sensing_ports = WaitForPortsFile(dir + "/sensing.ports", std::chrono::seconds(20));
  ASSERT_TRUE(sensing_ports.ok());
  const std::string config = dir + "/navigation.pbtxt";
  std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir
                        << "/navigation.ports\" shutdown_grace_s: 2 }\n"
                        << "sensing_address: \"" << sensing_ports->grpc_address << "\"\npolicy: \"frontier\"\n";
  auto navigation = ChildProcess::Start(BinaryPath("rackscan-navigation"), {"--config", config}, dir + "/navigation.log");
  ASSERT_TRUE(navigation.ok());
  auto navigation_ports = WaitForPortsFile(dir + "/navigation.ports", std::chrono::seconds(30));
  ASSERT_TRUE(navigation_ports.ok());
  auto sim = ChildProcess::Start(BinaryPath("rackscan-sim"),
                                 {"--sensing", sensing_ports->grpc_address, "--navigation",
                                  navigation_ports->grpc_address, "--warehouse", "small", "--seed", "4",
                                  "--speed_factor", "1"},
                                 dir + "/sim.log");
  ASSERT_TRUE(sim.ok());
  auto stub = v1::NavigationService::NewStub(
      grpc::CreateChannel(navigation_ports->grpc_address, grpc::InsecureChannelCredentials()));
  auto status = [&](v1::GetStatusResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetStatusRequest request;
    request.set_vehicle_id("agv-1");
    return stub->GetStatus(&context, request, response);
  };
  // Navigation learns of the vehicle from its first sensing frame.
  v1::GetStatusResponse initial;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!status(&initial).ok() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(status(&initial).ok());

  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::MoveRequest request;
    request.set_vehicle_id("agv-1");
    request.set_direction(v1::MOVE_DIRECTION_LEFT);
    request.set_amount(v1::MOVE_AMOUNT_LITTLE);
    v1::MoveResponse response;
    ASSERT_TRUE(stub->Move(&context, request, &response).ok());
    ASSERT_GT(response.planned_size(), 0);
    for (const auto& command : response.planned()) {
      EXPECT_EQ(command.action(), 3);  // forward, left, large steering
      EXPECT_GT(command.steering_rad(), 0.0);
    }
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::SetModeRequest request;
    request.set_vehicle_id("agv-1");
    request.set_mode(v1::NAVIGATION_MODE_EXPLORE);
    v1::SetModeResponse response;
    ASSERT_TRUE(stub->SetMode(&context, request, &response).ok());
    EXPECT_EQ(response.mode(), v1::NAVIGATION_MODE_EXPLORE);
  }
  // Exploring moves the vehicle.
  bool moved = false;
  const auto explore_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!moved && std::chrono::steady_clock::now() < explore_deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    v1::GetStatusResponse now;
    if (!status(&now).ok()) continue;
    moved = std::hypot(now.pose().x_m() - initial.pose().x_m(), now.pose().y_m() - initial.pose().y_m()) > 0.15;
  }
  EXPECT_TRUE(moved) << "the vehicle did not move in EXPLORE mode";
  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::StopRequest request;
    request.set_vehicle_id("agv-1");
    request.set_source("test");
    v1::StopResponse response;
    ASSERT_TRUE(stub->Stop(&context, request, &response).ok());
  }
  // The next control cycle's command is the stop.
  v1::GetStatusResponse stopped;
  const auto stop_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < stop_deadline &&
         !(status(&stopped).ok() && stopped.mode() == v1::NAVIGATION_MODE_STOPPED &&
           stopped.last_command().action() == -1)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(status(&stopped).ok());
  EXPECT_EQ(stopped.mode(), v1::NAVIGATION_MODE_STOPPED);
  EXPECT_EQ(stopped.last_command().action(), -1);
  EXPECT_EQ(stopped.last_command().speed_mps(), 0.0);
  EXPECT_THAT(stopped.safety_reason(), ::testing::HasSubstr("test"));
  {
    // A mode outside the enum is refused, and the vehicle stays stopped.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::SetModeRequest request;
    request.set_vehicle_id("agv-1");
    request.set_mode(static_cast<v1::NavigationMode>(42));
    v1::SetModeResponse response;
    const grpc::Status refused = stub->SetMode(&context, request, &response);
    EXPECT_EQ(refused.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(refused.error_message(), ::testing::HasSubstr("got 42"));
    v1::GetStatusResponse after;
    ASSERT_TRUE(status(&after).ok());
    EXPECT_EQ(after.mode(), v1::NAVIGATION_MODE_STOPPED);
  }
  {
    // A move that cannot be planned (a direction outside the enum, no distance or a negative one, a distance
    // over the 20 m limit) is refused with what is wrong, plans nothing and leaves the vehicle stopped, not
    // made MANUAL.
    struct BadMove {
      std::optional<v1::MoveDirection> direction;  // FORWARD when empty
      std::optional<double> metres;                // the amount's default when empty
      std::string named;
    };
    const BadMove bad_moves[] = {
        {static_cast<v1::MoveDirection>(42), std::nullopt, "direction must be FORWARD, BACKWARD, LEFT or RIGHT"},
        {std::nullopt, 0.0, "metres must be positive"},
        {std::nullopt, -1.5, "metres must be positive"},
        {std::nullopt, 25.0, "move distance must be in (0, 20] metres, got 25"}};
    for (const BadMove& bad : bad_moves) {
      grpc::ClientContext context;
      context.set_deadline(In(5));
      v1::MoveRequest request;
      request.set_vehicle_id("agv-1");
      request.set_direction(bad.direction.value_or(v1::MOVE_DIRECTION_FORWARD));
      if (bad.metres.has_value()) request.set_metres(*bad.metres);
      v1::MoveResponse response;
      const grpc::Status refused = stub->Move(&context, request, &response);
      EXPECT_EQ(refused.error_code(), grpc::INVALID_ARGUMENT) << bad.named;
      EXPECT_THAT(refused.error_message(), ::testing::HasSubstr(bad.named));
      EXPECT_EQ(response.planned_size(), 0) << bad.named;
    }
    v1::GetStatusResponse after;
    ASSERT_TRUE(status(&after).ok());
    EXPECT_EQ(after.mode(), v1::NAVIGATION_MODE_STOPPED);
    // A good move right after is planned: navigation still serves the vehicle.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::MoveRequest request;
    request.set_vehicle_id("agv-1");
    request.set_direction(v1::MOVE_DIRECTION_BACKWARD);
    request.set_metres(0.5);
    v1::MoveResponse response;
    const grpc::Status planned = stub->Move(&context, request, &response);
    ASSERT_TRUE(planned.ok()) << planned.error_message();
    EXPECT_GT(response.planned_size(), 0);
  }
  {
    // A stop or a move for a vehicle navigation has never heard of (a mistyped id) is NOT_FOUND, and does not
    // make it a vehicle.
    grpc::ClientContext stop_context;
    stop_context.set_deadline(In(5));
    v1::StopRequest stop;
    stop.set_vehicle_id("agv-l");
    v1::StopResponse stopped_nothing;
    const grpc::Status refused_stop = stub->Stop(&stop_context, stop, &stopped_nothing);
    EXPECT_EQ(refused_stop.error_code(), grpc::NOT_FOUND);
    EXPECT_THAT(refused_stop.error_message(), ::testing::HasSubstr("nothing was stopped"));
    grpc::ClientContext move_context;
    move_context.set_deadline(In(5));
    v1::MoveRequest move;
    move.set_vehicle_id("agv-l");
    move.set_direction(v1::MOVE_DIRECTION_FORWARD);
    v1::MoveResponse moved_nothing;
    EXPECT_EQ(stub->Move(&move_context, move, &moved_nothing).error_code(), grpc::NOT_FOUND);
    // So is a mode for it (until 2026-12-25 SetMode answered OK and made "agv-l" a vehicle).
    grpc::ClientContext mode_context;
    mode_context.set_deadline(In(5));
    v1::SetModeRequest mode;
    mode.set_vehicle_id("agv-l");
    mode.set_mode(v1::NAVIGATION_MODE_EXPLORE);
    v1::SetModeResponse mode_set;
    EXPECT_EQ(stub->SetMode(&mode_context, mode, &mode_set).error_code(), grpc::NOT_FOUND);
    grpc::ClientContext unknown_status_context;
    unknown_status_context.set_deadline(In(5));
    v1::GetStatusRequest unknown_status_request;
    unknown_status_request.set_vehicle_id("agv-l");
    v1::GetStatusResponse no_status;
    EXPECT_EQ(stub->GetStatus(&unknown_status_context, unknown_status_request, &no_status).error_code(),
              grpc::NOT_FOUND);
    grpc::ClientContext amount_context;
    amount_context.set_deadline(In(5));
    v1::MoveRequest odd_amount;
    odd_amount.set_vehicle_id("agv-1");
    odd_amount.set_direction(v1::MOVE_DIRECTION_FORWARD);
    odd_amount.set_amount(static_cast<v1::MoveAmount>(99));
    v1::MoveResponse not_planned;
    EXPECT_EQ(stub->Move(&amount_context, odd_amount, &not_planned).error_code(), grpc::INVALID_ARGUMENT)
        << "an amount outside the enum was driven as NORMAL";
    grpc::ClientContext status_context;
    status_context.set_deadline(In(5));
    v1::GetStatusRequest request;
    request.set_vehicle_id("agv-l");
    v1::GetStatusResponse unknown;
    EXPECT_EQ(stub->GetStatus(&status_context, request, &unknown).error_code(), grpc::NOT_FOUND);
  }

  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  navigation->Signal(SIGTERM);
  EXPECT_EQ(navigation->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  sensing->Signal(SIGTERM);
  EXPECT_EQ(sensing->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

// rackscan-navigation started against an in-process stand-in service on loopback: the stand-in's server, the
// navigation binary (frontier policy) with `input_field` pointing at the stand-in, and a stub for it.
struct NavigationWithStandIn {
  std::unique_ptr<grpc::Server> stand_in;
  std::optional<ChildProcess> navigation;
  std::unique_ptr<v1::NavigationService::Stub> stub;
  std::vector<std::unique_ptr<CommandStreamVehicle>> vehicles;

  // Empty `stub` when anything failed to start (the test then fails on it).
  // `extra_config`: more lines of the navigation options file.
  static NavigationWithStandIn Start(grpc::Service* service, const std::string& input_field,
                                     const std::string& name, const std::string& extra_config = "") {
    NavigationWithStandIn started;
    int port = 0;
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service);
    started.stand_in = builder.BuildAndStart();
    if (started.stand_in == nullptr || port <= 0) return started;
    const std::string dir = MakeTempDir(name);
    const std::string config = dir + "/navigation.pbtxt";
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir
                          << "/navigation.ports\" shutdown_grace_s: 2 }\n"
                          << input_field << ": \"127.0.0.1:" << port << "\"\npolicy: \"frontier\"\n"
                          << extra_config;
    auto navigation =
        ChildProcess::Start(BinaryPath("rackscan-navigation"), {"--config", config}, dir + "/navigation.log");
    if (!navigation.ok()) return started;
    started.navigation.emplace(std::move(*navigation));
    auto ports = WaitForPortsFile(dir + "/navigation.ports", std::chrono::seconds(30));
    if (!ports.ok()) return started;
    started.stub =
        v1::NavigationService::NewStub(grpc::CreateChannel(ports->grpc_address, grpc::InsecureChannelCredentials()));
    return started;
  }

  // Opens `vehicle_id`'s command stream, which makes navigation know the vehicle; held until Stop().
  bool AddVehicle(const std::string& vehicle_id) {
    vehicles.push_back(std::make_unique<CommandStreamVehicle>());
    return vehicles.back()->Join(stub.get(), vehicle_id);
  }

  // GetStatus of `vehicle_id`; empty when the call fails.
  std::optional<v1::GetStatusResponse> Status(const std::string& vehicle_id) {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetStatusRequest request;
    request.set_vehicle_id(vehicle_id);
    v1::GetStatusResponse status;
    if (!stub->GetStatus(&context, request, &status).ok()) return std::nullopt;
    return status;
  }

  // SIGTERM to navigation (expects a clean exit), then the stand-in's shutdown.
  void Stop() {
    vehicles.clear();
    navigation->Signal(SIGTERM);
    EXPECT_EQ(navigation->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
    stand_in->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  }
};

// A vehicle detection server that records which vehicles' streams are open at the same time. It stands in for
// rackscan-vehicle-detection because what is checked is how navigation subscribes, which the real service does
// not report; it sends an empty report every 100 ms, as the real one does between detections.
class StreamRecordingDetection final : public v1::VehicleDetectionService::Service {
 public:
  grpc::Status StreamDynamicVehicles(grpc::ServerContext* context, const v1::StreamDynamicVehiclesRequest* request,
                                     grpc::ServerWriter<v1::StreamDynamicVehiclesResponse>* writer) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_.insert(request->vehicle_id());
      if (open_.size() > most_open_at_once_.size()) most_open_at_once_ = open_;
    }
    while (!context->IsCancelled() && writer->Write(v1::StreamDynamicVehiclesResponse())) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    std::lock_guard<std::mutex> lock(mutex_);
    open_.erase(request->vehicle_id());
    return grpc::Status::OK;
  }
  std::set<std::string> most_open_at_once() {
    std::lock_guard<std::mutex> lock(mutex_);
    return most_open_at_once_;
  }

 private:
  std::mutex mutex_;
  std::set<std::string> open_;
  std::set<std::string> most_open_at_once_;
};

// Every vehicle navigation knows gets its own stream of moving vehicles, open for as long as navigation runs: a
// vehicle added later is not left waiting for another's stream to end.
TEST(NavigationIntegrationTest, FollowsTheMovingVehiclesOfEveryVehicleAtOnce) {
  StreamRecordingDetection detection;
  NavigationWithStandIn started =
      NavigationWithStandIn::Start(&detection, "vehicle_detection_address", "navigation_fleet");
  ASSERT_NE(started.stub, nullptr);
  ASSERT_TRUE(started.AddVehicle("agv-1"));
  const auto agv1_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (detection.most_open_at_once().count("agv-1") == 0 && std::chrono::steady_clock::now() < agv1_deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(detection.most_open_at_once().count("agv-1"), 1u);  // agv-1's stream is open before agv-2 exists
  ASSERT_TRUE(started.AddVehicle("agv-2"));
  ASSERT_TRUE(started.AddVehicle("agv-3"));
  const std::set<std::string> all = {"agv-1", "agv-2", "agv-3"};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (detection.most_open_at_once() != all && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(detection.most_open_at_once(), all);
  started.Stop();
}

// A vehicle detection server whose first stream reports one forklift crossing at 2 m/s every 100 ms for 3 s
// and then fails; later streams stay open and report nothing (the service is back but sees no vehicle).
class DetectionThatFails final : public v1::VehicleDetectionService::Service {
 public:
  grpc::Status StreamDynamicVehicles(grpc::ServerContext* context, const v1::StreamDynamicVehiclesRequest*,
                                     grpc::ServerWriter<v1::StreamDynamicVehiclesResponse>* writer) override {
    if (calls_++ == 0) {
      v1::StreamDynamicVehiclesResponse response;
      v1::DynamicVehicle* vehicle = response.add_vehicles();
      vehicle->mutable_pose()->set_x_m(5.0);
      vehicle->mutable_velocity_mps()->set_y(2.0);
      vehicle->set_length_m(2.4);
      vehicle->set_width_m(1.1);
      for (int report = 0; report < 30 && !context->IsCancelled(); ++report) {
        writer->Write(response);
        ++reports_;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      failed_ = true;
      return grpc::Status(grpc::UNAVAILABLE, "vehicle detection restarting");
    }
    while (!context->IsCancelled()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return grpc::Status::OK;
  }
  int reports() const { return reports_; }
  bool failed() const { return failed_; }

 private:
  std::atomic<int> calls_{0};
  std::atomic<int> reports_{0};
  std::atomic<bool> failed_{false};
};

// When a vehicle's detection stream fails, the vehicles it reported moving are no longer kept clear of as if
// they were still there; while fresh reports come, they are kept.
TEST(NavigationIntegrationTest, MovingVehiclesAreForgottenWhenTheDetectionStreamFails) {
  DetectionThatFails detection;
  NavigationWithStandIn started =
      NavigationWithStandIn::Start(&detection, "vehicle_detection_address", "navigation_detection_fails");
  ASSERT_NE(started.stub, nullptr);
  ASSERT_TRUE(started.AddVehicle("agv-1"));
  auto dynamic_vehicles = [&] {
    const std::optional<v1::GetStatusResponse> status = started.Status("agv-1");
    return status.has_value() ? static_cast<int>(status->dynamic_vehicles()) : -1;
  };
  auto wait_until = [](const std::function<bool()>& done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return done();
  };
  EXPECT_TRUE(wait_until([&] { return dynamic_vehicles() == 1; }));  // reported
  // 1.5 s of reports later, longer than a report is kept without a fresh one, the vehicle is still there.
  const int reports_then = detection.reports();
  ASSERT_TRUE(wait_until([&] { return detection.reports() >= reports_then + 15 || detection.failed(); }));
  if (!detection.failed()) {
    EXPECT_EQ(dynamic_vehicles(), 1);
  }
  ASSERT_TRUE(wait_until([&] { return detection.failed(); }));
  EXPECT_TRUE(wait_until([&] { return dynamic_vehicles() == 0; }));  // the stream failed: forgotten
  started.Stop();
}

// An inventory mapping server that sends two uncertain areas once and then nothing, as the real one does
// while the map does not change. It stands in for rackscan-inventory-mapping, which needs a session, frames
// and a detector to have any uncertain areas at all.
class OneShotUncertainAreas final : public v1::InventoryMappingService::Service {
 public:
  grpc::Status StreamUncertainAreas(grpc::ServerContext* context, const v1::StreamUncertainAreasRequest*,
                                    grpc::ServerWriter<v1::StreamUncertainAreasResponse>* writer) override {
    v1::StreamUncertainAreasResponse response;
    for (double x : {2.0, 4.0}) {
      v1::Cuboid* cuboid = response.add_areas()->mutable_cuboid();
      cuboid->set_frame("map");
      cuboid->mutable_center()->set_x(x);
      cuboid->mutable_center()->set_z(1.0);
      cuboid->mutable_size()->set_x(0.5);
      cuboid->mutable_size()->set_y(0.5);
      cuboid->mutable_size()->set_z(0.5);
    }
    if (!writer->Write(response)) return grpc::Status::OK;
    while (!context->IsCancelled()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return grpc::Status::OK;
  }
};

// A vehicle that joins after inventory mapping sent its uncertain areas is drawn to them too.
TEST(NavigationIntegrationTest, AVehicleThatJoinsLaterGetsTheUncertainAreasAlreadySent) {
  OneShotUncertainAreas inventory;
  NavigationWithStandIn started =
      NavigationWithStandIn::Start(&inventory, "inventory_mapping_address", "navigation_areas");
  ASSERT_NE(started.stub, nullptr);
  // A first vehicle shows when the areas have come; only then does agv-7 join.
  ASSERT_TRUE(started.AddVehicle("agv-1"));
  auto explore_areas = [&](const std::string& vehicle_id) {
    const std::optional<v1::GetStatusResponse> status = started.Status(vehicle_id);
    return status.has_value() ? static_cast<int>(status->explore_areas()) : -1;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (explore_areas("agv-1") != 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(explore_areas("agv-1"), 2);
  ASSERT_TRUE(started.AddVehicle("agv-7"));
  EXPECT_EQ(explore_areas("agv-7"), 2);
  started.Stop();
}

// The status a command stream of `vehicle_id` opens with: OK once its first command came (the stream is then
// closed again), else the status it ended with.
grpc::StatusCode OpenCommandStream(v1::NavigationService::Stub* stub, const std::string& vehicle_id,
                                   std::string* message) {
  grpc::ClientContext context;
  context.set_deadline(In(10));
  v1::StreamCommandsRequest request;
  request.set_vehicle_id(vehicle_id);
  std::unique_ptr<grpc::ClientReader<v1::StreamCommandsResponse>> reader = stub->StreamCommands(&context, request);
  v1::StreamCommandsResponse response;
  if (reader->Read(&response)) {
    context.TryCancel();
    (void)reader->Finish();
    return grpc::OK;
  }
  const grpc::Status status = reader->Finish();
  *message = status.error_message();
  return status.error_code();
}

// With max_vehicles known, a new vehicle is refused until one of them (not one with an open command stream) has
// been silent for forget_silent_vehicle_after_s; then it takes that one's place, and the forgotten one is
// unknown.
TEST(NavigationIntegrationTest, AFullFleetTakesANewVehicleOnlyInThePlaceOfOneSilentLongEnough) {
  constexpr double kForgetAfterS = 4.0;
  OneShotUncertainAreas inventory;
  NavigationWithStandIn started = NavigationWithStandIn::Start(
      &inventory, "inventory_mapping_address", "navigation_full_fleet",
      absl::StrCat("max_vehicles: 2\nforget_silent_vehicle_after_s: ", kForgetAfterS, "\n"));
  ASSERT_NE(started.stub, nullptr);
  auto known = [&](const std::string& vehicle_id) { return started.Status(vehicle_id).has_value(); };
  std::string message;
  // agv-1 opens its stream and closes it: silent from then on. agv-2 keeps its stream open.
  ASSERT_EQ(OpenCommandStream(started.stub.get(), "agv-1", &message), grpc::OK) << message;
  const auto agv1_silent_since = std::chrono::steady_clock::now();
  ASSERT_TRUE(started.AddVehicle("agv-2"));
  const grpc::StatusCode early = OpenCommandStream(started.stub.get(), "agv-3", &message);
  const double early_after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - agv1_silent_since).count();
  if (early_after_s < kForgetAfterS - 1.0) {  // else the machine was too slow for this part to say anything
    EXPECT_EQ(early, grpc::RESOURCE_EXHAUSTED) << "after " << early_after_s << " s";
    EXPECT_THAT(message, ::testing::HasSubstr("max_vehicles"));
    EXPECT_TRUE(known("agv-1"));
  }
  std::this_thread::sleep_until(agv1_silent_since +
                                std::chrono::milliseconds(static_cast<int>(kForgetAfterS * 1000) + 500));
  ASSERT_TRUE(started.AddVehicle("agv-3"));
  EXPECT_FALSE(known("agv-1"));  // forgotten to make room
  EXPECT_TRUE(known("agv-2"));   // its open stream hears from it every control cycle
  EXPECT_TRUE(known("agv-3"));
  // agv-2 and agv-3 both have open streams, so neither falls silent: no room, however long one waits.
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(kForgetAfterS * 1000) + 500));
  EXPECT_EQ(OpenCommandStream(started.stub.get(), "agv-4", &message), grpc::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(known("agv-2"));
  EXPECT_TRUE(known("agv-3"));
  started.Stop();
}

}  // namespace
}  // namespace rackscan::testing
