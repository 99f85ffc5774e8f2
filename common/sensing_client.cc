#include "common/sensing_client.h"

#include <algorithm>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "common/client_channel.h"

namespace rackscan {
namespace {

constexpr double kJitterFraction = 0.2;
constexpr char kSubscribedMetadataKey[] = "rackscan-subscribed";

// Keepalive on every sensing channel: a sensing that stopped answering (a stalled or SIGSTOPped process, a
// dropped link) fails the stream within time + timeout, where a blocked Write() or Read() had waited forever
// (found in review 2026-12-25: rackscan-sim, stuck in Write(), ignored SIGTERM for as long as sensing was
// stopped).
std::shared_ptr<grpc::Channel> CreateSensingChannel(const std::string& address) {
  return CreateClientChannel(address, ClientChannelOptions{.keepalive = true});
}

}  // namespace

Backoff::Backoff(const ReconnectOptions& options)
    : options_(options), current_(options.initial_backoff), random_(options.jitter_seed) {}

std::chrono::milliseconds Backoff::Next() {
  std::uniform_real_distribution<double> jitter(1.0 - kJitterFraction, 1.0 + kJitterFraction);
  const auto delay = std::chrono::milliseconds(static_cast<int64_t>(current_.count() * jitter(random_)));
  current_ = std::min(options_.max_backoff, current_ * 2);
  return delay;
}

void Backoff::Reset() { current_ = options_.initial_backoff; }

FrameSubscriber::FrameSubscriber(Options options, FrameCallback callback)
    : options_(std::move(options)), callback_(std::move(callback)) {}

FrameSubscriber::~FrameSubscriber() { Stop(); }

void FrameSubscriber::Start() { thread_ = std::thread([this] { Run(); }); }

void FrameSubscriber::Stop() {
  stopping_ = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_context_ != nullptr) active_context_->TryCancel();
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void FrameSubscriber::Run() {
  Backoff backoff(options_.reconnect);
  auto channel = CreateSensingChannel(options_.address);
  auto stub = v1::SensingService::NewStub(channel);
  v1::SubscribeRequest request;
  request.set_vehicle_id(options_.vehicle_id);
  for (v1::Channel c : options_.channels) request.add_channels(c);
  request.set_queue_frames(options_.queue_frames);
  while (!stopping_) {
    grpc::ClientContext context;
    // Subscriptions are long-lived: no deadline, but wait for the server to come back when it restarts.
    context.set_wait_for_ready(false);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) break;
      active_context_ = &context;
    }
    auto reader = stub->Subscribe(&context, request);
    bool got_any = false;
    reader->WaitForInitialMetadata();
    // Sensing marks a live subscription in its initial metadata; a failed call has none.
    if (context.GetServerInitialMetadata().count(kSubscribedMetadataKey) > 0) {
      ++connections_;
      backoff.Reset();
      got_any = true;
      v1::SubscribeResponse response;
      while (reader->Read(&response)) {
        ++frames_received_;
        frames_dropped_ += response.dropped_since_last();
        callback_(response.frame(), response.dropped_since_last());
      }
    }
    const grpc::Status status = reader->Finish();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      active_context_ = nullptr;
    }
    if (stopping_) break;
    const auto delay = backoff.Next();
    spdlog::warn("sensing subscription to {} ended ({}{}); retrying in {} ms", options_.address,
                 status.error_message(), got_any ? "" : ", never connected", delay.count());
    std::unique_lock<std::mutex> lock(mutex_);
    wake_.wait_for(lock, delay, [this] { return stopping_.load(); });
  }
}

FramePublisher::FramePublisher(std::string address, ReconnectOptions reconnect, AckCallback on_ack)
    : address_(std::move(address)), on_ack_(std::move(on_ack)), backoff_(reconnect) {
  channel_ = CreateSensingChannel(address_);
  stub_ = v1::SensingService::NewStub(channel_);
}

FramePublisher::~FramePublisher() { (void)Close(); }

absl::Status FramePublisher::Connect(std::chrono::system_clock::time_point deadline) {
  while (true) {
    if (channel_->WaitForConnected(std::min(deadline, std::chrono::system_clock::now() + std::chrono::seconds(1)))) {
      context_ = std::make_unique<grpc::ClientContext>();
      stream_ = stub_->PublishFrames(context_.get());
      ack_reader_ = std::thread([this] {
        v1::PublishFramesResponse ack;
        while (stream_->Read(&ack)) {
          ++acked_;
          if (!ack.accepted()) ++rejected_;
          if (on_ack_) on_ack_(ack);
        }
      });
      backoff_.Reset();
      return absl::OkStatus();
    }
    if (std::chrono::system_clock::now() >= deadline) {
      return absl::UnavailableError(absl::StrCat("sensing at ", address_, " is not reachable"));
    }
    std::this_thread::sleep_for(backoff_.Next());
  }
}

void FramePublisher::Disconnect() {
  if (!stream_) return;
  context_->TryCancel();
  if (ack_reader_.joinable()) ack_reader_.join();
  (void)stream_->Finish();
  stream_.reset();
  context_.reset();
}

absl::Status FramePublisher::Publish(const v1::Frame& frame, std::chrono::system_clock::time_point deadline) {
  v1::PublishFramesRequest request;
  // Borrowed for the write only; serialization does not modify the frame.
  request.unsafe_arena_set_allocated_frame(const_cast<v1::Frame*>(&frame));
  absl::Status status = absl::OkStatus();
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!stream_) {
      status = Connect(deadline);
      if (!status.ok()) break;
    }
    if (stream_->Write(request)) {
      status = absl::OkStatus();
      break;
    }
    spdlog::warn("publish stream to {} broke; reconnecting", address_);
    Disconnect();
    status = absl::UnavailableError(absl::StrCat("publish stream to ", address_, " broke"));
  }
  request.unsafe_arena_release_frame();
  return status;
}

absl::Status FramePublisher::Close() {
  if (!stream_) return absl::OkStatus();
  stream_->WritesDone();
  if (ack_reader_.joinable()) ack_reader_.join();
  const grpc::Status status = stream_->Finish();
  stream_.reset();
  context_.reset();
  if (!status.ok()) return absl::UnavailableError(status.error_message());
  return absl::OkStatus();
}

}  // namespace rackscan
