#include "services/sensing/sensing_service.h"

#include <set>

#include <spdlog/spdlog.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/status_conversion.h"
#include "common/vehicle_id.h"

namespace rackscan::sensing {
namespace {

constexpr uint32_t kDefaultMaxPoints = 524288;
constexpr uint32_t kDefaultMaxImageSidePx = 4096;
constexpr uint32_t kDefaultQueueFrames = 8;
constexpr uint64_t kDefaultRecordMaxBytes = uint64_t{16} << 30;
// A line that could come once per frame goes out for the first event and then every this many.
constexpr uint64_t kPerFrameLinesEvery = 100;
constexpr uint32_t kMaxQueueFrames = 1024;
constexpr double kDefaultMaxAbsCoordinateM = 1000.0;
// The largest limits the options may set: a coordinate bound of 1000 km, images of 16k x 16k, 16M points (256 MB
// of cloud, four times the default message limit).
constexpr double kMaxMaxAbsCoordinateM = 1e6;
constexpr uint32_t kMaxMaxImageSidePx = 16384;
constexpr uint32_t kMaxMaxPoints = uint32_t{1} << 24;
constexpr int32_t kDefaultPageSize = 100;
constexpr int32_t kMaxPageSize = 1000;
// How often a blocked Subscribe checks for cancellation and shutdown.
constexpr auto kSubscriberPoll = std::chrono::milliseconds(100);

// INVALID_ARGUMENT for a channel that is not POSE, IMAGE or CLOUD: a subscription to it would never deliver a
// frame, and GetLatest would never find one.
grpc::Status CheckChannels(const google::protobuf::RepeatedField<int>& channels) {
  for (int channel : channels) {
    if (channel != v1::CHANNEL_POSE && channel != v1::CHANNEL_IMAGE && channel != v1::CHANNEL_CLOUD) {
      return grpc::Status(grpc::INVALID_ARGUMENT,
                          absl::StrCat("channels: ", channel, " is not POSE, IMAGE or CLOUD (leave it empty for all)"));
    }
  }
  return grpc::Status::OK;
}

}  // namespace

absl::StatusOr<v1::SensingOptions> ResolveSensingOptions(v1::SensingOptions options) {
  *options.mutable_server() = WithServerDefaults(options.server());
  if (absl::Status status = ValidateServerOptions(options.server(), "server"); !status.ok()) return status;
  if (options.max_points() == 0) options.set_max_points(kDefaultMaxPoints);
  if (options.max_image_width() == 0) options.set_max_image_width(kDefaultMaxImageSidePx);
  if (options.max_image_height() == 0) options.set_max_image_height(kDefaultMaxImageSidePx);
  if (options.default_queue_frames() == 0) options.set_default_queue_frames(kDefaultQueueFrames);
  if (options.record_max_bytes() == 0) options.set_record_max_bytes(kDefaultRecordMaxBytes);
  if (options.max_abs_coordinate_m() == 0) options.set_max_abs_coordinate_m(kDefaultMaxAbsCoordinateM);
  if (options.default_queue_frames() > kMaxQueueFrames) {
    return absl::InvalidArgumentError(
        absl::StrCat("default_queue_frames: ", options.default_queue_frames(), " is above ", kMaxQueueFrames));
  }
  if (!(options.max_abs_coordinate_m() > 0 && options.max_abs_coordinate_m() <= kMaxMaxAbsCoordinateM)) {
    return absl::InvalidArgumentError(absl::StrCat("max_abs_coordinate_m: ", options.max_abs_coordinate_m(),
                                                   " must be in (0, ", kMaxMaxAbsCoordinateM, "] metres"));
  }
  // Beyond these a frame passes the check only to have its decoding allocate gigabytes.
  for (const auto& [field, side_px] : {std::pair<const char*, uint32_t>{"max_image_width", options.max_image_width()},
                                       {"max_image_height", options.max_image_height()}}) {
    if (side_px > kMaxMaxImageSidePx) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ": ", side_px, " px is above ", kMaxMaxImageSidePx, " px"));
    }
  }
  if (options.max_points() > kMaxMaxPoints) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_points: ", options.max_points(), " is above ", kMaxMaxPoints));
  }
  for (int i = 0; i < options.fleet_size(); ++i) {
    if (!IsValidVehicleId(options.fleet(i))) {
      return absl::InvalidArgumentError(absl::StrCat("fleet[", i, "]: ", InvalidVehicleIdMessage(options.fleet(i))));
    }
  }
  return options;
}

FrameHubOptions ToHubOptions(const v1::SensingOptions& options) {
  FrameHubOptions hub;
  hub.limits.cloud.max_points = options.max_points();
  hub.limits.cloud.max_abs_coordinate_m = static_cast<float>(options.max_abs_coordinate_m());
  hub.limits.image.max_width = options.max_image_width();
  hub.limits.image.max_height = options.max_image_height();
  hub.limits.full_image_decode = options.full_image_decode();
  hub.default_queue_frames = options.default_queue_frames();
  hub.fleet = std::set<std::string>(options.fleet().begin(), options.fleet().end());
  return hub;
}

absl::StatusOr<std::unique_ptr<SensingService>> SensingService::Create(const v1::SensingOptions& options,
                                                                       FrameHub* hub) {
  std::unique_ptr<SensingService> service(new SensingService(hub));
  if (!options.record_path().empty()) {
    absl::StatusOr<FrameLogWriter> writer =
        FrameLogWriter::OpenForAppend(options.record_path(), options.record_max_bytes());
    if (!writer.ok()) return writer.status();
    service->log_.emplace(std::move(*writer));
  }
  return service;
}

grpc::Status SensingService::PublishFrames(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::PublishFramesResponse, v1::PublishFramesRequest>* stream) {
  const OpenStreams::Registration registration(&publishers_, context);
  if (!registration.accepted()) return grpc::Status(grpc::UNAVAILABLE, "sensing is shutting down");
  std::set<std::string> vehicles_on_stream;
  v1::PublishFramesRequest request;
  while (!context->IsCancelled() && !shutting_down_ && stream->Read(&request)) {
    v1::Frame* frame = request.mutable_frame();
    v1::PublishFramesResponse ack;
    ack.set_vehicle_id(frame->vehicle_id());
    ack.set_sequence(frame->sequence());
    ack.set_stamp_ns(frame->stamp_ns());
    if (vehicles_on_stream.insert(frame->vehicle_id()).second) hub_->SetConnected(frame->vehicle_id(), true);
    // The log gets its copy before the hub takes the frame.
    std::optional<v1::Frame> log_copy;
    if (log_.has_value()) log_copy = *frame;
    const FrameVerdict verdict = hub_->Publish(std::move(*frame));
    ack.set_accepted(verdict.accepted);
    if (!verdict.accepted) {
      ack.set_rejection(verdict.rejection);
      ack.set_reason(verdict.reason);
      static EveryNthEvent rejected_frames(kPerFrameLinesEvery);
      if (uint64_t n = 0; rejected_frames.Count(&n)) {
        spdlog::warn("rejected frame {} of '{}' ({} rejected so far): {}", ack.sequence(), ack.vehicle_id(), n,
                     verdict.reason);
      }
    } else if (log_copy.has_value()) {
      std::lock_guard<std::mutex> lock(log_mutex_);
      const absl::Status status = log_->Append(*log_copy);
      if (!status.ok()) {
        // One line per 1000 failures, not one per frame: a full disk must not also fill the log's disk.
        if (record_failures_.Count(&frames_not_recorded_)) {
          spdlog::error("{} ({} frame(s) not recorded so far)", status.ToString(), frames_not_recorded_);
        }
        record_failing_ = true;
      } else if (record_failing_) {
        spdlog::info("recording again ({} frame(s) could not be recorded so far)", frames_not_recorded_);
        record_failing_ = false;
      }
    }
    if (!stream->Write(ack)) break;
  }
  for (const std::string& vehicle_id : vehicles_on_stream) hub_->SetConnected(vehicle_id, false);
  if (log_.has_value()) {
    std::lock_guard<std::mutex> lock(log_mutex_);
    (void)log_->Flush();
  }
  return grpc::Status::OK;
}

grpc::Status SensingService::Subscribe(grpc::ServerContext* context, const v1::SubscribeRequest* request,
                                       grpc::ServerWriter<v1::SubscribeResponse>* writer) {
  if (grpc::Status channels = CheckChannels(request->channels()); !channels.ok()) return channels;
  absl::StatusOr<std::shared_ptr<Subscription>> subscription = hub_->Subscribe(
      request->vehicle_id(), ChannelMask::FromProto(request->channels()), request->queue_frames());
  if (!subscription.ok()) return ToGrpcStatus(subscription.status());
  // Tells the client the subscription is live before the first frame arrives (common/sensing_client.cc).
  context->AddInitialMetadata("rackscan-subscribed", "1");
  writer->SendInitialMetadata();
  v1::SubscribeResponse response;
  while (!context->IsCancelled() && !shutting_down_) {
    std::optional<Subscription::Delivery> delivery = (*subscription)->Next(kSubscriberPoll);
    if (!delivery.has_value()) {
      if ((*subscription)->closed()) break;
      continue;
    }
    // The frame is shared with other subscribers and only read here: the response borrows it for the
    // write (serialization is const) instead of copying megabytes per subscriber.
    response.unsafe_arena_set_allocated_frame(const_cast<v1::Frame*>(delivery->frame.get()));
    response.set_dropped_since_last(delivery->dropped_since_last);
    const bool written = writer->Write(response);
    response.unsafe_arena_release_frame();
    if (!written) break;
  }
  hub_->Unsubscribe(*subscription);
  if (shutting_down_) return grpc::Status(grpc::UNAVAILABLE, "sensing is shutting down; resubscribe later");
  return grpc::Status::OK;
}

grpc::Status SensingService::GetLatest(grpc::ServerContext*, const v1::GetLatestRequest* request,
                                       v1::GetLatestResponse* response) {
  if (!IsValidVehicleId(request->vehicle_id())) {
    return grpc::Status(grpc::INVALID_ARGUMENT, InvalidVehicleIdMessage(request->vehicle_id()));
  }
  if (grpc::Status channels = CheckChannels(request->channels()); !channels.ok()) return channels;
  absl::StatusOr<FramePtr> frame = hub_->Latest(request->vehicle_id(), ChannelMask::FromProto(request->channels()));
  if (!frame.ok()) return ToGrpcStatus(frame.status());
  *response->mutable_frame() = **frame;
  return grpc::Status::OK;
}

grpc::Status SensingService::ListVehicles(grpc::ServerContext*, const v1::ListVehiclesRequest* request,
                                          v1::ListVehiclesResponse* response) {
  if (request->page_size() < 0 || request->page_size() > kMaxPageSize) {
    return grpc::Status(grpc::INVALID_ARGUMENT, absl::StrCat("page_size must be in 0..", kMaxPageSize));
  }
  const int32_t page_size = request->page_size() == 0 ? kDefaultPageSize : request->page_size();
  // The page token is the last vehicle id of the previous page; vehicles are listed in id order.
  const std::string& after = request->page_token();
  if (!after.empty() && !IsValidVehicleId(after)) {
    return grpc::Status(grpc::INVALID_ARGUMENT, "page_token is not one this service issued");
  }
  for (v1::VehicleState& state : hub_->Vehicles()) {
    if (!after.empty() && state.vehicle_id() <= after) continue;
    if (response->vehicles_size() == page_size) {
      response->set_next_page_token(response->vehicles(page_size - 1).vehicle_id());
      break;
    }
    *response->add_vehicles() = std::move(state);
  }
  return grpc::Status::OK;
}

void SensingService::Shutdown() {
  shutting_down_ = true;
  hub_->CloseAll();
  publishers_.CancelAll();
}

}  // namespace rackscan::sensing
