#ifndef RACKSCAN_SERVICES_SENSING_FRAME_HUB_H_
#define RACKSCAN_SERVICES_SENSING_FRAME_HUB_H_

// The heart of sensing, without gRPC: validates published frames, enforces per-vehicle monotonic stamps and
// the fleet list, keeps the newest frame per vehicle, and fans frames out to subscribers. Each subscriber has
// a bounded queue: when full, the oldest frame is dropped and counted, so a slow subscriber never grows
// memory and never slows a fast one. Thread-safe.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "rackscan/v1/sensing.pb.h"
#include "services/sensing/frame_validator.h"

namespace rackscan::sensing {

using FramePtr = std::shared_ptr<const v1::Frame>;

struct FrameHubOptions {
  FrameLimits limits;
  // Queue length for subscribers that ask for 0.
  uint32_t default_queue_frames = 8;
  // Empty admits every well-formed vehicle id, up to 256 of them.
  std::set<std::string> fleet;
  // Where the hub reads the time: a frame's arrival (for the rate), and when a vehicle was last heard from
  // (for forgetting one silent for 5 minutes). A test seam, so that tests can let time pass without waiting;
  // everything else keeps the steady clock. Called from the publishing and querying threads, possibly at once,
  // never under the hub's lock; empty is the steady clock.
  std::function<std::chrono::steady_clock::time_point()> clock = std::chrono::steady_clock::now;
};

// Which parts of a frame a subscriber gets; a frame with none of them is not delivered.
struct ChannelMask {
  bool pose = true;
  bool image = true;
  bool cloud = true;
  bool all() const { return pose && image && cloud; }
  static ChannelMask FromProto(const google::protobuf::RepeatedField<int>& channels);
};

class Subscription {
 public:
  struct Delivery {
    FramePtr frame;
    // Frames lost to this subscriber's full queue since the previous delivery.
    uint64_t dropped_since_last = 0;
  };

  // Waits up to `timeout` for the next frame. nullopt on timeout or once Close() was called (check closed()).
  std::optional<Delivery> Next(std::chrono::milliseconds timeout);
  // Wakes Next() and makes it return nullopt from now on. Idempotent.
  void Close();
  bool closed() const;
  uint64_t dropped_total() const;

 private:
  friend class FrameHub;
  Subscription(std::string vehicle_id, ChannelMask channels, uint32_t capacity)
      : vehicle_id_(std::move(vehicle_id)), channels_(channels), capacity_(capacity) {}
  // Queues a frame, dropping the oldest when full. Returns true when a frame was dropped.
  bool Offer(FramePtr frame);

  const std::string vehicle_id_;  // empty: every vehicle
  const ChannelMask channels_;
  const uint32_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<FramePtr> queue_;
  uint64_t dropped_pending_ = 0;
  uint64_t dropped_total_ = 0;
  bool closed_ = false;
};

class FrameHub {
 public:
  explicit FrameHub(FrameHubOptions options);

  // Validates and, when accepted, stores and fans out the frame. Never blocks on subscribers.
  FrameVerdict Publish(v1::Frame frame);

  // A subscription to one vehicle (empty id: all) on the given channels; queue_frames 0 takes the default.
  // INVALID_ARGUMENT for a queue above 1024 or a malformed vehicle id.
  absl::StatusOr<std::shared_ptr<Subscription>> Subscribe(const std::string& vehicle_id, ChannelMask channels,
                                                          uint32_t queue_frames);
  void Unsubscribe(const std::shared_ptr<Subscription>& subscription);

  // The newest accepted frame of a vehicle that carries any of `channels`, stripped to them (the frames a
  // subscription to those channels gets); NOT_FOUND when there is none. A vehicle that sends its camera and
  // its lidars in separate frames still has its latest cloud found when its latest frame is an image.
  absl::StatusOr<FramePtr> Latest(const std::string& vehicle_id, ChannelMask channels) const;

  // Marks a publisher stream of the vehicle open or closed, for `connected`.
  void SetConnected(const std::string& vehicle_id, bool connected);

  // Every vehicle that published or is in the fleet list, sorted by id.
  std::vector<v1::VehicleState> Vehicles() const;

  // Closes every subscription (at shutdown).
  void CloseAll();

 private:
  // A ticket lock: Publish takes a ticket under mutex_ when it accepts a frame, prepares the copies for its
  // subscribers without any lock, and offers them only when every frame accepted before has been offered.
  struct DeliveryOrder {
    std::mutex mutex;
    std::condition_variable turn;
    uint64_t next_ticket = 0;     // guarded by FrameHub::mutex_
    uint64_t now_serving = 0;     // guarded by mutex
  };
  struct VehicleRecord {
    int64_t last_stamp_ns = 0;
    uint64_t accepted = 0;
    uint64_t rejected = 0;
    uint64_t late = 0;
    uint64_t dropped = 0;
    int connections = 0;
    // The newest accepted frame carrying a pose, an image and a cloud (one frame may be all three).
    FramePtr latest_with_pose;
    FramePtr latest_with_image;
    FramePtr latest_with_cloud;
    // Arrival times of the recent accepted frames, for the rate.
    std::deque<std::chrono::steady_clock::time_point> recent_arrivals;
    // When its record was made or it last published a frame or (dis)connected.
    std::chrono::steady_clock::time_point last_heard;
    // Hands the vehicle's accepted frames to subscribers in the order they were accepted (shared, so that a
    // fan-out under way outlives a forgotten record).
    std::shared_ptr<DeliveryOrder> delivery_order = std::make_shared<DeliveryOrder>();
  };

  FrameVerdict Admit(const v1::Frame& frame);
  // options_.clock's time, or the steady clock's when it is empty.
  std::chrono::steady_clock::time_point Now() const;
  // Without a fleet list and with kMaxUnlistedVehicles records: forgets the record of the vehicle silent
  // longest if it is not connected and has been silent for kForgetVehicleAfterSilence; false when none may go.
  // Caller holds mutex_.
  bool MakeRoomLocked(std::chrono::steady_clock::time_point now);

  const FrameHubOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, VehicleRecord> vehicles_;
  std::vector<std::shared_ptr<Subscription>> subscriptions_;
};

// A copy of `frame` with only the masked channels; returns `frame` itself when the mask is all.
FramePtr StripFrame(const FramePtr& frame, ChannelMask channels);
bool HasAnyChannel(const v1::Frame& frame, ChannelMask channels);

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_FRAME_HUB_H_
