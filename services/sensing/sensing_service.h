#ifndef RACKSCAN_SERVICES_SENSING_SENSING_SERVICE_H_
#define RACKSCAN_SERVICES_SENSING_SENSING_SERVICE_H_

// The thin gRPC adapter over FrameHub (rackscan.v1.SensingService). Every handler maps absl::Status to
// grpc::Status in one place (common/status_conversion.h); streaming handlers end on cancellation or Shutdown().

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>

#include "absl/status/statusor.h"
#include "common/logging.h"
#include "common/open_streams.h"
#include "rackscan/v1/sensing.grpc.pb.h"
#include "rackscan/v1/sensing_options.pb.h"
#include "services/sensing/frame_hub.h"
#include "services/sensing/frame_log.h"

namespace rackscan::sensing {

// Fills defaults into unset fields and checks ranges; INVALID_ARGUMENT names the field.
absl::StatusOr<v1::SensingOptions> ResolveSensingOptions(v1::SensingOptions options);
FrameHubOptions ToHubOptions(const v1::SensingOptions& options);

class SensingService final : public v1::SensingService::Service {
 public:
  // `hub` must outlive the service. When options.record_path is set, accepted frames are appended there.
  static absl::StatusOr<std::unique_ptr<SensingService>> Create(const v1::SensingOptions& options, FrameHub* hub);

  grpc::Status PublishFrames(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::PublishFramesResponse, v1::PublishFramesRequest>* stream) override;
  grpc::Status Subscribe(grpc::ServerContext* context, const v1::SubscribeRequest* request,
                         grpc::ServerWriter<v1::SubscribeResponse>* writer) override;
  grpc::Status GetLatest(grpc::ServerContext* context, const v1::GetLatestRequest* request,
                         v1::GetLatestResponse* response) override;
  grpc::Status ListVehicles(grpc::ServerContext* context, const v1::ListVehiclesRequest* request,
                            v1::ListVehiclesResponse* response) override;

  // Ends every open Subscribe stream and cancels every PublishFrames stream (also one waiting for its next
  // frame; the publisher sees CANCELLED and reconnects to the next instance); call before the server's Shutdown.
  void Shutdown();

 private:
  explicit SensingService(FrameHub* hub) : hub_(hub) {}

  FrameHub* hub_;
  std::atomic<bool> shutting_down_{false};
  OpenStreams publishers_;
  std::mutex log_mutex_;
  std::optional<FrameLogWriter> log_;
  // A failing recording logs its first failure, then every 1000th.
  EveryNthEvent record_failures_{1000};
  uint64_t frames_not_recorded_ = 0;  // guarded by log_mutex_
  bool record_failing_ = false;       // the last Append failed (guarded by log_mutex_)
};

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_SENSING_SERVICE_H_
