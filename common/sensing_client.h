#ifndef RACKSCAN_COMMON_SENSING_CLIENT_H_
#define RACKSCAN_COMMON_SENSING_CLIENT_H_

// Clients of the sensing service that survive its restarts: FrameSubscriber (consumers: inventory mapping,
// vehicle detection, navigation) and FramePublisher (vehicles: the simulator, replay). Both reconnect with
// exponential backoff and seeded jitter.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "rackscan/v1/sensing.grpc.pb.h"

namespace rackscan {

struct ReconnectOptions {
  std::chrono::milliseconds initial_backoff{100};
  std::chrono::milliseconds max_backoff{5000};
  // Seeds the jitter so tests are repeatable.
  uint64_t jitter_seed = 1;
};

// Exponential backoff with +-20 % jitter; Reset() after a success.
class Backoff {
 public:
  explicit Backoff(const ReconnectOptions& options);
  std::chrono::milliseconds Next();
  void Reset();

 private:
  ReconnectOptions options_;
  std::chrono::milliseconds current_;
  std::mt19937_64 random_;
};

class FrameSubscriber {
 public:
  // Called on the subscriber's thread for every frame, with the frames lost to the server-side queue.
  using FrameCallback = std::function<void(const v1::Frame& frame, uint64_t dropped_since_last)>;

  struct Options {
    std::string address;             // host:port of sensing
    std::string vehicle_id;          // empty: every vehicle
    std::vector<v1::Channel> channels;  // empty: every channel
    uint32_t queue_frames = 0;       // 0: the service default
    ReconnectOptions reconnect;
  };

  FrameSubscriber(Options options, FrameCallback callback);
  ~FrameSubscriber();
  FrameSubscriber(const FrameSubscriber&) = delete;
  FrameSubscriber& operator=(const FrameSubscriber&) = delete;

  // Starts the background thread; it subscribes, and resubscribes after every failure until Stop().
  void Start();
  // Cancels the stream and joins the thread. Idempotent.
  void Stop();

  uint64_t frames_received() const { return frames_received_; }
  uint64_t frames_dropped() const { return frames_dropped_; }
  // Streams opened successfully (1 + reconnects).
  uint64_t connections() const { return connections_; }

 private:
  void Run();

  const Options options_;
  const FrameCallback callback_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> frames_received_{0};
  std::atomic<uint64_t> frames_dropped_{0};
  std::atomic<uint64_t> connections_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
  grpc::ClientContext* active_context_ = nullptr;  // guarded by mutex_
  std::thread thread_;
};

// Publishes frames on one PublishFrames stream, pipelined: Publish() returns once the frame is written and a
// reader thread collects acknowledgements. When the stream breaks, the next Publish() reconnects (with
// backoff) and the frame is sent on the new stream. Not thread-safe: one publisher per vehicle thread.
class FramePublisher {
 public:
  using AckCallback = std::function<void(const v1::PublishFramesResponse& ack)>;

  FramePublisher(std::string address, ReconnectOptions reconnect, AckCallback on_ack = nullptr);
  ~FramePublisher();
  FramePublisher(const FramePublisher&) = delete;
  FramePublisher& operator=(const FramePublisher&) = delete;

  // UNAVAILABLE when sensing cannot be reached before `deadline`.
  absl::Status Publish(const v1::Frame& frame, std::chrono::system_clock::time_point deadline);
  // Half-closes the stream and waits for the remaining acknowledgements.
  absl::Status Close();

  uint64_t acked() const { return acked_; }
  uint64_t rejected() const { return rejected_; }

 private:
  absl::Status Connect(std::chrono::system_clock::time_point deadline);
  void Disconnect();

  const std::string address_;
  const AckCallback on_ack_;
  Backoff backoff_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SensingService::Stub> stub_;
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::PublishFramesRequest, v1::PublishFramesResponse>> stream_;
  std::thread ack_reader_;
  std::atomic<uint64_t> acked_{0};
  std::atomic<uint64_t> rejected_{0};
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_SENSING_CLIENT_H_
