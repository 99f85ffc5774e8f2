// rackscan-sim: the warehouse digital twin as a vehicle like any other. It publishes each AGV's frames to
// sensing and drives each AGV by the commands navigation streams to it (or by the scripted aisle sweep with
// --route when no navigation runs). Reconnects to both when they restart. Stops on SIGTERM or --duration_s.
//
//   rackscan-sim --sensing HOST:PORT [--navigation HOST:PORT] [--vehicle agv] [--vehicles N] [--seed S]
//                [--warehouse small|medium|large] [--route] [--speed_factor 1] [--duration_s T]
//                [--layout_out FILE] [--truth_out FILE]

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "common/client_channel.h"
#include "common/logging.h"
#include "common/sensing_client.h"
#include "common/server_bootstrap.h"
#include "common/vehicle_id.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "services/sensing/frame_validator.h"
#include "services/simulator/simulator.h"
#include "services/simulator/vehicle/sim_frame_converter.h"

ABSL_FLAG(std::string, sensing, "127.0.0.1:50051", "host:port of sensing.");
ABSL_FLAG(std::string, navigation, "", "host:port of navigation; empty drives without it.");
ABSL_FLAG(std::string, vehicle, "agv", "Vehicle id prefix: AGVs are named PREFIX-1 .. PREFIX-N.");
ABSL_FLAG(int, vehicles, 1, "Number of AGVs sharing the world (1..8).");
ABSL_FLAG(uint64_t, seed, 1, "World seed.");
ABSL_FLAG(std::string, warehouse, "medium", "small, medium or large.");
ABSL_FLAG(bool, route, false, "Drive the scripted aisle sweep whenever navigation gives no command.");
ABSL_FLAG(double, speed_factor, 1.0, "Simulated seconds per wall second (0.01..1000); 0 = as fast as possible.");
ABSL_FLAG(double, duration_s, 0.0, "Stop after this much simulated time; 0 = until SIGTERM.");
ABSL_FLAG(std::string, layout_out, "", "Write the warehouse layout JSON (for WMS import) here.");
ABSL_FLAG(std::string, truth_out, "", "Write the ground truth JSON (boxes, vehicle scripts) here.");
ABSL_FLAG(std::string, image_encoding, "jpeg", "png or jpeg.");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn or error.");

namespace rackscan::sim {
namespace {

// A command that is older than this (wall time) is not applied: the AGV stops, as a real one would.
constexpr auto kCommandTimeout = std::chrono::milliseconds(500);
constexpr double kFramePeriodS = 0.1;
constexpr int kMaxVehicles = 8;
// --speed_factor other than 0 (as fast as possible): simulated seconds per wall second.
constexpr double kMinSpeedFactor = 0.01;
constexpr double kMaxSpeedFactor = 1000.0;

struct LatestCommand {
  v1::DriveCommand command;
  std::chrono::steady_clock::time_point received;
  bool valid = false;
};

// Follows navigation's command stream for one AGV, reconnecting with backoff until stopped.
class CommandFollower {
 public:
  CommandFollower(const std::string& address, std::string vehicle_id)
      : vehicle_id_(std::move(vehicle_id)),
        stub_(v1::NavigationService::NewStub(CreateClientChannel(address, {.keepalive = true}))) {
    thread_ = std::thread([this] { Run(); });
  }
  // Ends the stream and returns once the following thread has. stopping_ is set under mutex_, and the thread
  // checks it under mutex_ before it publishes a new call's context, so no call opens after the cancel.
  ~CommandFollower() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      if (context_ != nullptr) context_->TryCancel();
    }
    wake_.notify_all();
    thread_.join();
  }

  LatestCommand latest() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_;
  }

 private:
  void Run() {
    ReconnectOptions reconnect_options;
    Backoff backoff(reconnect_options);
    while (!stopping_) {
      grpc::ClientContext context;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stopping_) break;
        context_ = &context;
      }
      v1::StreamCommandsRequest request;
      request.set_vehicle_id(vehicle_id_);
      auto reader = stub_->StreamCommands(&context, request);
      v1::StreamCommandsResponse response;
      while (reader->Read(&response)) {
        backoff.Reset();
        std::lock_guard<std::mutex> lock(mutex_);
        latest_ = LatestCommand{response.command(), std::chrono::steady_clock::now(), true};
      }
      const grpc::Status status = reader->Finish();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        context_ = nullptr;
      }
      if (stopping_) break;
      spdlog::debug("navigation stream for {} ended: {}", vehicle_id_, status.error_message());
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, backoff.Next(), [this] { return stopping_.load(); });
    }
  }

  const std::string vehicle_id_;
  std::unique_ptr<v1::NavigationService::Stub> stub_;
  std::atomic<bool> stopping_{false};
  mutable std::mutex mutex_;
  std::condition_variable wake_;  // the destructor's, for the backoff between calls
  grpc::ClientContext* context_ = nullptr;
  LatestCommand latest_;
  std::thread thread_;
};

int Run() {
  const int vehicles = absl::GetFlag(FLAGS_vehicles);
  const double speed_factor = absl::GetFlag(FLAGS_speed_factor);
  // Beyond these the wall-clock pacing overflows (1e-300) or sleeps for years between steps, during which
  // SIGTERM waits (1e-9).
  const bool paced_in_range = speed_factor == 0 || (speed_factor >= kMinSpeedFactor && speed_factor <= kMaxSpeedFactor);
  if (vehicles < 1 || vehicles > kMaxVehicles || !paced_in_range || !(absl::GetFlag(FLAGS_duration_s) >= 0)) {
    std::cerr << "rackscan-sim: --vehicles must be 1.." << kMaxVehicles << ", --speed_factor 0 or within ["
              << kMinSpeedFactor << ", " << kMaxSpeedFactor << "], --duration_s >= 0\n";
    return 2;
  }
  // Sensing refuses every frame of an id it does not take; better to say so now than to publish into the void.
  for (int n = 1; n <= vehicles; ++n) {
    const std::string wire_id = absl::StrCat(absl::GetFlag(FLAGS_vehicle), "-", n);
    if (!IsValidVehicleId(wire_id)) {
      std::cerr << "rackscan-sim: --vehicle '" << absl::GetFlag(FLAGS_vehicle) << "' makes an invalid id: "
                << InvalidVehicleIdMessage(wire_id) << "\n";
      return 2;
    }
  }
  const absl::StatusOr<WarehousePreset> preset = ParseWarehousePreset(absl::GetFlag(FLAGS_warehouse));
  if (!preset.ok()) {
    std::cerr << "rackscan-sim: " << preset.status().message() << "\n";
    return 2;
  }
  const std::string encoding_name = absl::GetFlag(FLAGS_image_encoding);
  if (encoding_name != "png" && encoding_name != "jpeg") {
    std::cerr << "rackscan-sim: --image_encoding must be png or jpeg\n";
    return 2;
  }
  SimulatorOptions options;
  options.seed = absl::GetFlag(FLAGS_seed);
  options.warehouse = *preset;
  options.num_agvs = vehicles;
  options.start_on_route = absl::GetFlag(FLAGS_route);
  auto simulator = Simulator::Create(options);
  if (!simulator.ok()) {
    std::cerr << "rackscan-sim: " << simulator.status().message() << "\n";
    return 2;
  }
  for (const auto& [path, json] : {std::pair{absl::GetFlag(FLAGS_layout_out), LayoutToJson((*simulator)->warehouse())},
                                   std::pair{absl::GetFlag(FLAGS_truth_out),
                                             GroundTruthToJson((*simulator)->warehouse())}}) {
    if (path.empty()) continue;
    // Written beside and renamed into place, so a reader waiting for the file never sees half of it.
    const std::string partial = path + ".partial";
    {
      std::ofstream file(partial);
      file << json.dump(1) << "\n";
      if (!file) {
        std::cerr << "rackscan-sim: cannot write '" << partial << "'\n";
        return 1;
      }
    }
    if (std::rename(partial.c_str(), path.c_str()) != 0) {
      std::cerr << "rackscan-sim: cannot rename '" << partial << "' to '" << path << "'\n";
      return 1;
    }
  }
  // The simulator names its AGVs agv-1..agv-N; the wire names use the requested prefix.
  std::map<std::string, std::string> wire_id;
  for (const std::string& id : (*simulator)->agv_ids()) {
    wire_id[id] = absl::GetFlag(FLAGS_vehicle) + id.substr(id.find('-'));
  }
  std::map<std::string, std::unique_ptr<FramePublisher>> publishers;
  std::map<std::string, std::unique_ptr<CommandFollower>> followers;
  for (const auto& [id, name] : wire_id) {
    publishers[id] = std::make_unique<FramePublisher>(absl::GetFlag(FLAGS_sensing), ReconnectOptions());
    if (!absl::GetFlag(FLAGS_navigation).empty()) {
      followers[id] = std::make_unique<CommandFollower>(absl::GetFlag(FLAGS_navigation), name);
    }
  }
  FrameConversionOptions conversion;
  conversion.epoch_offset_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count();
  conversion.image_encoding = encoding_name == "png" ? v1::IMAGE_ENCODING_PNG : v1::IMAGE_ENCODING_JPEG;
  conversion.position_sigma_m = options.localization_noise_xy_m;
  spdlog::info("simulating {} warehouse (seed {}) with {} AGV(s), {} boxes", absl::GetFlag(FLAGS_warehouse),
               options.seed, vehicles, (*simulator)->warehouse().boxes.size());

  const auto wall_start = std::chrono::steady_clock::now();
  std::map<std::string, bool> on_route;
  uint64_t published = 0;
  while (!TakePendingTerminationSignal()) {
    const double duration_s = absl::GetFlag(FLAGS_duration_s);
    if (duration_s > 0 && (*simulator)->time_s() >= duration_s) break;
    for (const auto& [id, name] : wire_id) {
      LatestCommand latest;
      if (const auto it = followers.find(id); it != followers.end()) latest = it->second->latest();
      const bool fresh = latest.valid && std::chrono::steady_clock::now() - latest.received < kCommandTimeout;
      // A fresh stop (speed 0) from navigation wins over the route.
      if (fresh) {
        absl::Status status = latest.command.action() >= 0
                                  ? (*simulator)->SetAction(id, latest.command.action())
                                  : (*simulator)->SetDriveCommand(id, {0.0, 0.0});
        if (!status.ok()) spdlog::warn("{}: {}", name, status.ToString());
        on_route[id] = false;
      } else if (absl::GetFlag(FLAGS_route)) {
        if (!on_route[id]) (void)(*simulator)->FollowRoute(id);
        on_route[id] = true;
      } else {
        (void)(*simulator)->SetDriveCommand(id, {0.0, 0.0});
        on_route[id] = false;
      }
    }
    absl::StatusOr<std::vector<SensorFrame>> frames = (*simulator)->Step(kFramePeriodS);
    if (!frames.ok()) {
      spdlog::error("{}", frames.status().ToString());
      return 1;
    }
    for (SensorFrame& frame : *frames) {
      const std::string agv = frame.vehicle_id;
      frame.vehicle_id = wire_id[agv];
      absl::StatusOr<v1::Frame> wire = ToWireFrame(frame, options, conversion);
      if (!wire.ok()) {
        spdlog::error("{}", wire.status().ToString());
        continue;
      }
      const absl::Status status =
          publishers[agv]->Publish(*wire, std::chrono::system_clock::now() + std::chrono::seconds(2));
      if (!status.ok()) {
        spdlog::warn("{}: {}", frame.vehicle_id, status.ToString());
      } else {
        ++published;
      }
    }
    if (speed_factor > 0) {
      std::this_thread::sleep_until(
          wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>((*simulator)->time_s() / speed_factor)));
    }
  }
  uint64_t rejected = 0;
  for (auto& [id, publisher] : publishers) {
    (void)publisher->Close();
    rejected += publisher->rejected();
  }
  spdlog::info("stopped after {:.1f} simulated s, {} frames published, {} rejected by sensing, {} collisions",
               (*simulator)->time_s(), published, rejected, (*simulator)->collisions().size());
  // Frames sensing refused are frames nobody mapped: not a successful run.
  return rejected == 0 ? 0 : 1;
}

}  // namespace
}  // namespace rackscan::sim

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  absl::SetProgramUsageMessage("rackscan-sim --sensing HOST:PORT [--navigation HOST:PORT] [--vehicles N] ...");
  absl::ParseCommandLine(argc, argv);
  rackscan::InitLogging("sim", absl::GetFlag(FLAGS_log_level));
  return rackscan::sim::Run();
}
