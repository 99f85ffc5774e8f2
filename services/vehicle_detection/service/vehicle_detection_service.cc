#include "services/vehicle_detection/service/vehicle_detection_service.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/cloud_codec.h"
#include "common/logging.h"
#include "common/proto_geometry.h"
#include "common/server_bootstrap.h"
#include "common/status_conversion.h"
#include "common/vehicle_id.h"
#include "services/inventory_mapping/store/warehouse_layout.h"
#include "spdlog/spdlog.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr char kDefaultSensingAddress[] = "127.0.0.1:50051";
constexpr char kDefaultPreset[] = "warehouse";
constexpr char kDefaultVirtualScan[] = "improved";
constexpr uint32_t kDefaultStreamQueueScans = 16;
constexpr uint32_t kMaxStreamQueueScans = 1024;
constexpr uint64_t kDefaultSeed = 1;
constexpr double kSecondsPerNanosecond = 1e-9;
constexpr char kMapFrame[] = "map";
// How often a blocked StreamDynamicVehicles checks for cancellation and shutdown.
constexpr auto kStreamPoll = std::chrono::milliseconds(100);
// The most vehicles followed at once, and how long one must be silent before its detector makes room.
constexpr size_t kMaxDetectors = 64;
constexpr auto kForgetDetectorAfterSilence = std::chrono::seconds(60);
// A line that could come once per frame goes out for the first event and then every this many.
constexpr uint64_t kPerFrameLinesEvery = 100;
}  // namespace

absl::StatusOr<v1::VehicleDetectionOptions> ResolveServiceOptions(v1::VehicleDetectionOptions options) {
  *options.mutable_server() = WithServerDefaults(options.server());
  if (absl::Status status = ValidateServerOptions(options.server(), "server"); !status.ok()) return status;
  if (options.sensing_address().empty()) options.set_sensing_address(kDefaultSensingAddress);
  if (!IsHostPort(options.sensing_address())) {
    return absl::InvalidArgumentError(
        absl::StrCat("sensing_address: '", options.sensing_address(), "' must be host:port"));
  }
  if (options.preset().empty()) options.set_preset(kDefaultPreset);
  if (options.virtual_scan().empty()) options.set_virtual_scan(kDefaultVirtualScan);
  if (options.stream_queue_scans() == 0) options.set_stream_queue_scans(kDefaultStreamQueueScans);
  if (options.seed() == 0) options.set_seed(kDefaultSeed);
  if (options.stream_queue_scans() > kMaxStreamQueueScans) {
    return absl::InvalidArgumentError(absl::StrCat("stream_queue_scans: ", options.stream_queue_scans(),
                                                   " is above ", kMaxStreamQueueScans));
  }
  if (absl::StatusOr<DetectorOptions> detector = ToDetectorOptions(options); !detector.ok()) {
    return detector.status();
  }
  return options;
}

absl::Status ApplyLayout(const std::string& layout_path, DetectorOptions* detector) {
  std::ifstream in(layout_path);
  if (!in) {
    return absl::NotFoundError(absl::StrCat("layout_path: cannot read '", layout_path, "'"));
  }
  std::stringstream text;
  text << in.rdbuf();
  const bool csv = layout_path.size() > 4 && layout_path.compare(layout_path.size() - 4, 4, ".csv") == 0;
  absl::StatusOr<inventory::WarehouseLayout> layout =
      csv ? inventory::ParseLayoutCsv(text.str()) : inventory::ParseLayoutJson(text.str());
  if (!layout.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("layout_path '", layout_path, "': ", layout.status().message()));
  }
  std::vector<KeepOutZone> zones;
  for (const inventory::LayoutRack& rack : layout->racks) zones.push_back(KeepOutZoneOf(rack.footprint));
  for (const Cuboid& column : layout->columns) zones.push_back(KeepOutZoneOf(column));
  detector->floor.reset();
  if (layout->has_floor) {
    for (const KeepOutZone& wall : KeepOutZonesOutsideFloor(layout->floor_min_m, layout->floor_max_m)) {
      zones.push_back(wall);
    }
    detector->floor = FloorRectangle{layout->floor_min_m, layout->floor_max_m};
  }
  detector->keep_out_zones = std::move(zones);
  return absl::OkStatus();
}

absl::StatusOr<DetectorOptions> ToDetectorOptions(const v1::VehicleDetectionOptions& options) {
  DetectorOptions detector;
  if (options.preset() == "warehouse" || options.preset().empty()) {
    detector = WarehouseForkliftOptions();
  } else if (options.preset() == "road") {
    detector = RoadCarOptions();
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("preset: '", options.preset(), "' is not one of \"warehouse\", \"road\""));
  }
  if (options.virtual_scan() == "improved" || options.virtual_scan().empty()) {
    detector.virtual_scan.type = VirtualScanType::kImproved;
  } else if (options.virtual_scan() == "original") {
    detector.virtual_scan.type = VirtualScanType::kOriginal;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("virtual_scan: '", options.virtual_scan(), "' is not one of \"improved\", \"original\""));
  }
  if (options.vehicle_length_m() != 0) detector.model.length_m = options.vehicle_length_m();
  if (options.vehicle_width_m() != 0) detector.model.width_m = options.vehicle_width_m();
  if (options.seed() != 0) detector.seed = options.seed();
  if (options.has_lidar_height_m()) detector.differencing.lidar_height_m = options.lidar_height_m();
  if (options.has_slow_difference_interval_s()) {
    detector.motion.slow_difference_interval_s = options.slow_difference_interval_s();
  }
  if (!options.layout_path().empty()) {
    if (absl::Status applied = ApplyLayout(options.layout_path(), &detector); !applied.ok()) return applied;
  }
  if (absl::Status status = ValidateOptions(detector); !status.ok()) {
    // The detector names its own fields; a person set the option that fills it.
    constexpr std::pair<const char*, const char*> kOptionOfField[] = {
        {"model.length_m", "vehicle_length_m"},
        {"model.width_m", "vehicle_width_m"},
        {"differencing.lidar_height_m", "lidar_height_m"},
        {"motion.slow_difference_interval_s", "slow_difference_interval_s"}};
    for (const auto& [field, option] : kOptionOfField) {
      if (absl::StrContains(status.message(), field)) {
        return absl::InvalidArgumentError(absl::StrCat(option, ": ", status.message()));
      }
    }
    return absl::InvalidArgumentError(absl::StrCat("detector options: ", status.message()));
  }
  return detector;
}

absl::StatusOr<DecodedScan> DecodeScan(const v1::Frame& frame, const std::string& what) {
  if (!frame.has_cloud() || frame.cloud().point_count() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": the frame has no lidar points (cloud missing or empty)"));
  }
  if (!frame.has_pose() || !frame.pose().has_pose()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": the frame has no pose (map <- base_link is required)"));
  }
  DecodedScan scan;
  absl::StatusOr<PointCloud> cloud = DecodeCloud(frame.cloud());
  if (!cloud.ok()) return absl::InvalidArgumentError(absl::StrCat(what, ".cloud: ", cloud.status().message()));
  scan.cloud = *std::move(cloud);
  absl::StatusOr<Rigid3> pose = FromProto(frame.pose().pose());
  if (!pose.ok()) return absl::InvalidArgumentError(absl::StrCat(what, ".pose: ", pose.status().message()));
  scan.map_from_vehicle = *pose;
  scan.stamp_ns = frame.stamp_ns() != 0 ? frame.stamp_ns() : frame.pose().stamp_ns();
  return scan;
}

v1::StreamDynamicVehiclesResponse ToProto(const DetectionResult& result, const std::string& vehicle_id,
                                          int64_t stamp_ns) {
  v1::StreamDynamicVehiclesResponse response;
  response.set_vehicle_id(vehicle_id);
  response.set_stamp_ns(stamp_ns);
  for (const DynamicVehicle& vehicle : result.vehicles) {
    v1::DynamicVehicle* out = response.add_vehicles();
    out->set_track_id(static_cast<uint64_t>(vehicle.id));
    *out->mutable_pose() = rackscan::ToProto(vehicle.pose_map, kMapFrame);
    out->mutable_velocity_mps()->set_x(vehicle.velocity_map_mps.x());
    out->mutable_velocity_mps()->set_y(vehicle.velocity_map_mps.y());
    out->set_length_m(vehicle.length_m);
    out->set_width_m(vehicle.width_m);
    out->set_confidence(vehicle.confidence);
  }
  return response;
}

absl::StatusOr<std::unique_ptr<VehicleDetectionService>> VehicleDetectionService::Create(
    const v1::VehicleDetectionOptions& options) {
  absl::StatusOr<DetectorOptions> detector = ToDetectorOptions(options);
  if (!detector.ok()) return detector.status();
  return std::unique_ptr<VehicleDetectionService>(new VehicleDetectionService(options, *detector));
}

grpc::Status VehicleDetectionService::DetectOnce(grpc::ServerContext* context, const v1::DetectOnceRequest* request,
                                                 v1::DetectOnceResponse* response) {
  if (request->scans_size() == 0) {
    return grpc::Status(grpc::INVALID_ARGUMENT, "scans: at least one frame with cloud and pose is required");
  }
  if (request->scans_size() > kMaxDetectOnceScans) {
    return grpc::Status(grpc::INVALID_ARGUMENT, absl::StrCat("scans: ", request->scans_size(),
                                                             " frames given, at most ", kMaxDetectOnceScans));
  }
  // Decode and check every scan before running anything, so a bad scan costs no detection work.
  std::vector<DecodedScan> scans;
  scans.reserve(request->scans_size());
  for (int i = 0; i < request->scans_size(); ++i) {
    absl::StatusOr<DecodedScan> scan = DecodeScan(request->scans(i), absl::StrCat("scans[", i, "]"));
    if (!scan.ok()) return ToGrpcStatus(scan.status());
    scans.push_back(*std::move(scan));
  }
  absl::StatusOr<std::unique_ptr<VehicleDetector>> detector = VehicleDetector::Create(detector_options_);
  if (!detector.ok()) return ToGrpcStatus(detector.status());
  for (int i = 0; i < static_cast<int>(scans.size()); ++i) {
    if (context != nullptr && context->IsCancelled()) {
      return grpc::Status(grpc::CANCELLED, "DetectOnce cancelled by the client");
    }
    absl::StatusOr<DetectionResult> result = (*detector)->ProcessScan(
        scans[i].cloud, scans[i].map_from_vehicle, static_cast<double>(scans[i].stamp_ns) * kSecondsPerNanosecond);
    if (!result.ok()) {
      return ToGrpcStatus(absl::Status(result.status().code(),
                                       absl::StrCat("scans[", i, "]: ", result.status().message())));
    }
    *response->add_per_scan() = ToProto(*result, request->scans(i).vehicle_id(), scans[i].stamp_ns);
  }
  return grpc::Status::OK;
}

void VehicleDetectionService::OnFrame(const v1::Frame& frame) {
  if (shutting_down_) return;
  // Pose-only frames (no cloud) are expected on the POSE channel; only scans are detected on.
  if (!frame.has_cloud() || frame.cloud().point_count() == 0) return;
  absl::StatusOr<DecodedScan> scan = DecodeScan(frame, absl::StrCat(frame.vehicle_id(), "#", frame.sequence()));
  if (!scan.ok()) {
    ++frames_rejected_;
    static EveryNthEvent undecodable(kPerFrameLinesEvery);
    if (uint64_t n = 0; undecodable.Count(&n)) {
      spdlog::warn("skipping frame ({} so far): {}", n, std::string(scan.status().message()));
    }
    return;
  }
  absl::StatusOr<DetectionResult> result;
  {
    std::lock_guard<std::mutex> lock(detectors_mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (detectors_.size() >= kMaxDetectors && detectors_.count(frame.vehicle_id()) == 0) {
      // A detector holds about 5 MB of scan history: the vehicle silent longest makes room, if it has been
      // silent long enough (found in review: 100 made-up ids took 500 MB, for good).
      auto silent = std::min_element(detectors_.begin(), detectors_.end(), [](const auto& a, const auto& b) {
        return a.second.last_scan_at < b.second.last_scan_at;
      });
      if (now - silent->second.last_scan_at < kForgetDetectorAfterSilence) {
        ++frames_rejected_;
        static EveryNthEvent no_room(kPerFrameLinesEvery);
        if (uint64_t n = 0; no_room.Count(&n)) {
          spdlog::warn("no detector for {} ({} frames so far): {} vehicles are followed and none has been silent "
                       "for {} s",
                       frame.vehicle_id(), n, kMaxDetectors,
                       std::chrono::duration_cast<std::chrono::seconds>(kForgetDetectorAfterSilence).count());
        }
        return;
      }
      spdlog::info("forgetting the detector of {}, silent the longest, for {}", silent->first, frame.vehicle_id());
      detectors_.erase(silent);
    }
    VehicleState& vehicle = detectors_[frame.vehicle_id()];
    vehicle.last_scan_at = now;
    if (vehicle.detector == nullptr) {
      absl::StatusOr<std::unique_ptr<VehicleDetector>> created = VehicleDetector::Create(detector_options_);
      if (!created.ok()) {
        spdlog::error("cannot create a detector for {}: {}", frame.vehicle_id(), created.status().ToString());
        detectors_.erase(frame.vehicle_id());
        return;
      }
      vehicle.detector = *std::move(created);
      spdlog::info("detecting vehicles around {}", frame.vehicle_id());
    } else if (scan->stamp_ns < vehicle.last_stamp_ns) {
      // A restarted source, a replay or a clock step: the detector would refuse every scan until the stamps
      // passed the old ones. A repeated stamp is a duplicate and is refused as such.
      spdlog::warn("scans of {} went back in time from {} s to {} s; detection starts afresh", frame.vehicle_id(),
                   static_cast<double>(vehicle.last_stamp_ns) * kSecondsPerNanosecond,
                   static_cast<double>(scan->stamp_ns) * kSecondsPerNanosecond);
      vehicle.detector->Reset();
    }
    result = vehicle.detector->ProcessScan(scan->cloud, scan->map_from_vehicle,
                                           static_cast<double>(scan->stamp_ns) * kSecondsPerNanosecond);
    if (result.ok()) vehicle.last_stamp_ns = scan->stamp_ns;
  }
  if (!result.ok()) {
    ++frames_rejected_;
    static EveryNthEvent refused(kPerFrameLinesEvery);
    if (uint64_t n = 0; refused.Count(&n)) {
      spdlog::warn("skipping frame {}#{} ({} so far): {}", frame.vehicle_id(), frame.sequence(), n,
                   std::string(result.status().message()));
    }
    return;
  }
  ++frames_processed_;
  Publish(ToProto(*result, frame.vehicle_id(), scan->stamp_ns));
}

void VehicleDetectionService::Publish(const v1::StreamDynamicVehiclesResponse& response) {
  std::lock_guard<std::mutex> lock(streams_mutex_);
  for (Stream* stream : streams_) {
    if (stream->vehicle_id != response.vehicle_id()) continue;
    stream->queue.push_back(response);
    while (stream->queue.size() > options_.stream_queue_scans()) stream->queue.pop_front();
  }
  streams_changed_.notify_all();
}

grpc::Status VehicleDetectionService::StreamDynamicVehicles(
    grpc::ServerContext* context, const v1::StreamDynamicVehiclesRequest* request,
    grpc::ServerWriter<v1::StreamDynamicVehiclesResponse>* writer) {
  if (!IsValidVehicleId(request->vehicle_id())) {
    return grpc::Status(grpc::INVALID_ARGUMENT, InvalidVehicleIdMessage(request->vehicle_id()));
  }
  if (options_.disable_sensing()) {
    return grpc::Status(grpc::FAILED_PRECONDITION,
                        "this server runs with disable_sensing: true; only DetectOnce is available");
  }
  Stream stream;
  stream.vehicle_id = request->vehicle_id();
  {
    std::lock_guard<std::mutex> lock(streams_mutex_);
    streams_.insert(&stream);
  }
  bool write_failed = false;
  while (!context->IsCancelled() && !shutting_down_ && !write_failed) {
    std::deque<v1::StreamDynamicVehiclesResponse> batch;
    {
      std::unique_lock<std::mutex> lock(streams_mutex_);
      streams_changed_.wait_for(lock, kStreamPoll, [&] { return !stream.queue.empty() || shutting_down_; });
      batch.swap(stream.queue);
    }
    for (const v1::StreamDynamicVehiclesResponse& response : batch) {
      if (!writer->Write(response)) {
        write_failed = true;
        break;
      }
    }
  }
  {
    std::lock_guard<std::mutex> lock(streams_mutex_);
    streams_.erase(&stream);
  }
  if (shutting_down_) return grpc::Status(grpc::UNAVAILABLE, "vehicle detection is shutting down; reconnect later");
  return grpc::Status::OK;
}

void VehicleDetectionService::Shutdown() {
  shutting_down_ = true;
  std::lock_guard<std::mutex> lock(streams_mutex_);
  streams_changed_.notify_all();
}

}  // namespace rackscan::vehicle_detection
