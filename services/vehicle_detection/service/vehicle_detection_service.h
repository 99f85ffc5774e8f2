#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_SERVICE_VEHICLE_DETECTION_SERVICE_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_SERVICE_VEHICLE_DETECTION_SERVICE_H_

// The gRPC adapter over the vehicle detector library (rackscan.v1.VehicleDetectionService).
//
// Live path: OnFrame() is fed every sensing frame (CLOUD + POSE, every vehicle) by a FrameSubscriber; one
// VehicleDetector per observing vehicle runs on the subscriber's thread and each result is handed to the
// StreamDynamicVehicles streams of that vehicle (bounded queues, the oldest result dropped when a client is
// slow). Batch path: DetectOnce runs a fresh detector over the request's scans on the calling thread.
// Every handler maps absl::Status to grpc::Status in one place (common/status_conversion.h); streams end on
// cancellation or Shutdown(). Thread-safe.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include "absl/status/statusor.h"
#include "rackscan/v1/sensor.pb.h"
#include "rackscan/v1/vehicle_detection.grpc.pb.h"
#include "rackscan/v1/vehicle_detection_options.pb.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/vehicle_detector.h"

namespace rackscan::vehicle_detection {

// Most scans in one DetectOnce request (vehicle_detection.proto).
inline constexpr int kMaxDetectOnceScans = 64;

// Fills defaults into unset fields and checks them; INVALID_ARGUMENT names the field.
absl::StatusOr<v1::VehicleDetectionOptions> ResolveServiceOptions(v1::VehicleDetectionOptions options);
// The detector options a resolved service configuration stands for (preset, virtual scan, sizes, seed, lidar
// height, and the static map of layout_path: NOT_FOUND when the file cannot be read, INVALID_ARGUMENT when it
// does not parse).
absl::StatusOr<DetectorOptions> ToDetectorOptions(const v1::VehicleDetectionOptions& options);
// Sets the static map of a layout file (JSON, or CSV by its .csv extension) into `detector`: the rack
// footprints and the building's columns as keep-out zones and, when the layout has its floor rectangle, the
// zones outside it and the floor itself (DetectorOptions::floor). NOT_FOUND / INVALID_ARGUMENT as ToDetectorOptions.
absl::Status ApplyLayout(const std::string& layout_path, DetectorOptions* detector);

// One frame's cloud and pose, decoded and checked: INVALID_ARGUMENT naming `what` (e.g. "scans[3]") for a
// missing or malformed cloud or pose. The stamp is the frame's stamp_ns, else the pose's.
struct DecodedScan {
  PointCloud cloud;
  Rigid3 map_from_vehicle = Rigid3::Identity();
  int64_t stamp_ns = 0;
};
absl::StatusOr<DecodedScan> DecodeScan(const v1::Frame& frame, const std::string& what);

// Converts a detector result to the wire message.
v1::StreamDynamicVehiclesResponse ToProto(const DetectionResult& result, const std::string& vehicle_id,
                                          int64_t stamp_ns);

class VehicleDetectionService final : public v1::VehicleDetectionService::Service {
 public:
  // `options` resolved by ResolveServiceOptions. INVALID_ARGUMENT when the detector options are bad.
  static absl::StatusOr<std::unique_ptr<VehicleDetectionService>> Create(const v1::VehicleDetectionOptions& options);

  grpc::Status StreamDynamicVehicles(grpc::ServerContext* context, const v1::StreamDynamicVehiclesRequest* request,
                                     grpc::ServerWriter<v1::StreamDynamicVehiclesResponse>* writer) override;
  // `context` may be null (in-process callers, tests).
  grpc::Status DetectOnce(grpc::ServerContext* context, const v1::DetectOnceRequest* request,
                          v1::DetectOnceResponse* response) override;

  // Feeds one sensing frame to the detector of its vehicle and publishes the result. Frames without a cloud
  // or a pose, or that the detector rejects, are logged and skipped (the detector's state is unchanged).
  void OnFrame(const v1::Frame& frame);

  // Ends every open StreamDynamicVehicles stream; call before the server's Shutdown.
  void Shutdown();

  uint64_t frames_processed() const { return frames_processed_; }
  uint64_t frames_rejected() const { return frames_rejected_; }

 private:
  struct Stream {
    std::string vehicle_id;
    std::deque<v1::StreamDynamicVehiclesResponse> queue;
  };

  VehicleDetectionService(v1::VehicleDetectionOptions options, DetectorOptions detector_options)
      : options_(std::move(options)), detector_options_(detector_options) {}
  void Publish(const v1::StreamDynamicVehiclesResponse& response);

  const v1::VehicleDetectionOptions options_;
  const DetectorOptions detector_options_;
  std::atomic<bool> shutting_down_{false};
  std::atomic<uint64_t> frames_processed_{0};
  std::atomic<uint64_t> frames_rejected_{0};

  struct VehicleState {
    std::unique_ptr<VehicleDetector> detector;
    int64_t last_stamp_ns = 0;  // of the last scan the detector accepted
    std::chrono::steady_clock::time_point last_scan_at;  // when that scan came
  };
  std::mutex detectors_mutex_;  // Guards detectors_ (OnFrame runs on one thread, but keep it safe).
  std::map<std::string, VehicleState> detectors_;

  std::mutex streams_mutex_;
  std::condition_variable streams_changed_;
  std::set<Stream*> streams_;  // guarded by streams_mutex_
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_SERVICE_VEHICLE_DETECTION_SERVICE_H_
