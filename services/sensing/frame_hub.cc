#include "services/sensing/frame_hub.h"

#include <algorithm>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/clock_restart.h"
#include "common/vehicle_id.h"

namespace rackscan::sensing {
namespace {

constexpr uint32_t kMaxQueueFrames = 1024;
constexpr auto kRateWindow = std::chrono::seconds(5);
// Without a fleet list, the most vehicles sensing keeps a record (and the newest frames) of: each costs up to
// three frames of memory, and ids are the publishers' to choose (found in review: 3000 ids, 3004 records).
constexpr size_t kMaxUnlistedVehicles = 256;
// A disconnected vehicle silent this long may be forgotten to make room for a new one.
constexpr auto kForgetVehicleAfterSilence = std::chrono::minutes(5);

}  // namespace

ChannelMask ChannelMask::FromProto(const google::protobuf::RepeatedField<int>& channels) {
  if (channels.empty()) return ChannelMask();
  ChannelMask mask{false, false, false};
  for (int channel : channels) {
    if (channel == v1::CHANNEL_POSE) mask.pose = true;
    if (channel == v1::CHANNEL_IMAGE) mask.image = true;
    if (channel == v1::CHANNEL_CLOUD) mask.cloud = true;
  }
  return mask;
}

bool HasAnyChannel(const v1::Frame& frame, ChannelMask channels) {
  return (channels.pose && frame.has_pose()) || (channels.image && frame.has_image()) ||
         (channels.cloud && frame.has_cloud());
}

// "pose, image" for a mask of those two.
std::string ChannelNames(ChannelMask channels) {
  std::vector<absl::string_view> names;
  if (channels.pose) names.push_back("pose");
  if (channels.image) names.push_back("image");
  if (channels.cloud) names.push_back("cloud");
  return absl::StrJoin(names, ", ");
}

FramePtr StripFrame(const FramePtr& frame, ChannelMask channels) {
  if (channels.all()) return frame;
  auto stripped = std::make_shared<v1::Frame>();
  stripped->set_vehicle_id(frame->vehicle_id());
  stripped->set_sequence(frame->sequence());
  stripped->set_stamp_ns(frame->stamp_ns());
  if (channels.pose && frame->has_pose()) *stripped->mutable_pose() = frame->pose();
  if (channels.image && frame->has_image()) {
    *stripped->mutable_image() = frame->image();
    *stripped->mutable_camera() = frame->camera();
  }
  if (channels.cloud && frame->has_cloud()) {
    *stripped->mutable_cloud() = frame->cloud();
    *stripped->mutable_lidars() = frame->lidars();
  }
  // Consumers of one channel still need the pose to place it in the map.
  if ((channels.image || channels.cloud) && frame->has_pose()) *stripped->mutable_pose() = frame->pose();
  return stripped;
}

std::optional<Subscription::Delivery> Subscription::Next(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  ready_.wait_for(lock, timeout, [this] { return closed_ || !queue_.empty(); });
  if (closed_ || queue_.empty()) return std::nullopt;
  Delivery delivery{std::move(queue_.front()), dropped_pending_};
  queue_.pop_front();
  dropped_pending_ = 0;
  return delivery;
}

void Subscription::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  ready_.notify_all();
}

bool Subscription::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

uint64_t Subscription::dropped_total() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_total_;
}

bool Subscription::Offer(FramePtr frame) {
  bool dropped = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return false;
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++dropped_pending_;
      ++dropped_total_;
      dropped = true;
    }
    queue_.push_back(std::move(frame));
  }
  ready_.notify_one();
  return dropped;
}

bool FrameHub::MakeRoomLocked(std::chrono::steady_clock::time_point now) {
  if (!options_.fleet.empty() || vehicles_.size() < kMaxUnlistedVehicles) return true;
  auto silent = vehicles_.end();
  for (auto it = vehicles_.begin(); it != vehicles_.end(); ++it) {
    if (it->second.connections > 0) continue;
    if (silent == vehicles_.end() || it->second.last_heard < silent->second.last_heard) silent = it;
  }
  if (silent == vehicles_.end() || now - silent->second.last_heard < kForgetVehicleAfterSilence) return false;
  spdlog::info("forgetting vehicle '{}', disconnected and silent the longest, to make room", silent->first);
  vehicles_.erase(silent);
  return true;
}

FrameHub::FrameHub(FrameHubOptions options) : options_(std::move(options)) {
  for (const std::string& vehicle_id : options_.fleet) vehicles_[vehicle_id];
}

std::chrono::steady_clock::time_point FrameHub::Now() const {
  return options_.clock ? options_.clock() : std::chrono::steady_clock::now();
}

FrameVerdict FrameHub::Admit(const v1::Frame& frame) {
  if (!options_.fleet.empty() && options_.fleet.count(frame.vehicle_id()) == 0) {
    return FrameVerdict::Reject(v1::FRAME_REJECTION_UNKNOWN_VEHICLE,
                                absl::StrCat("vehicle '", frame.vehicle_id(), "' is not in the configured fleet"));
  }
  return ValidateFrame(frame, options_.limits);
}

FrameVerdict FrameHub::Publish(v1::Frame frame) {
  // Validation (image decoding above all) runs outside the lock so vehicles do not wait on each other.
  FrameVerdict verdict = Admit(frame);
  const auto now = Now();
  std::vector<std::shared_ptr<Subscription>> receivers;
  FramePtr stored;
  std::shared_ptr<DeliveryOrder> order;
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!verdict.accepted && verdict.rejection == v1::FRAME_REJECTION_UNKNOWN_VEHICLE) {
      // An unknown or malformed id gets no record: a typo must not grow the fleet list.
      return verdict;
    }
    if (vehicles_.count(frame.vehicle_id()) == 0 && !MakeRoomLocked(now)) {
      return FrameVerdict::Reject(
          v1::FRAME_REJECTION_UNKNOWN_VEHICLE,
          absl::StrCat("sensing already knows ", kMaxUnlistedVehicles, " vehicles, none disconnected and silent for ",
                       std::chrono::duration_cast<std::chrono::seconds>(kForgetVehicleAfterSilence).count(),
                       " s, and has no fleet list; vehicle '", frame.vehicle_id(),
                       "' is refused (list the fleet in the options to choose which vehicles)"));
    }
    VehicleRecord& vehicle = vehicles_[frame.vehicle_id()];
    vehicle.last_heard = now;
    if (verdict.accepted && IsClockRestart(frame.stamp_ns(), vehicle.last_stamp_ns)) {
      // Far behind the last stamp: the vehicle's clock started again (a restarted simulator, a replay from its
      // start), or the last stamp was wrong (one frame stamped INT64_MAX used to lock the vehicle out until
      // sensing restarted; found in review). Either way the stamps count from here.
      spdlog::warn("{}: stamp {} ns is {} s before the last one; taken as the vehicle's clock starting again",
                   frame.vehicle_id(), frame.stamp_ns(),
                   static_cast<double>(vehicle.last_stamp_ns - frame.stamp_ns()) * 1e-9);
      vehicle.last_stamp_ns = 0;
    }
    if (verdict.accepted && frame.stamp_ns() <= vehicle.last_stamp_ns) {
      ++vehicle.late;
      verdict = FrameVerdict::Reject(v1::FRAME_REJECTION_LATE_STAMP,
                                     absl::StrCat("stamp ", frame.stamp_ns(), " ns is not after the vehicle's last stamp ",
                                                  vehicle.last_stamp_ns, " ns"));
    }
    if (!verdict.accepted) {
      ++vehicle.rejected;
      return verdict;
    }
    vehicle.last_stamp_ns = frame.stamp_ns();
    ++vehicle.accepted;
    vehicle.recent_arrivals.push_back(now);
    while (!vehicle.recent_arrivals.empty() && now - vehicle.recent_arrivals.front() > kRateWindow) {
      vehicle.recent_arrivals.pop_front();
    }
    stored = std::make_shared<const v1::Frame>(std::move(frame));
    if (stored->has_pose()) vehicle.latest_with_pose = stored;
    if (stored->has_image()) vehicle.latest_with_image = stored;
    if (stored->has_cloud()) vehicle.latest_with_cloud = stored;
    for (const auto& subscription : subscriptions_) {
      if (subscription->vehicle_id_.empty() || subscription->vehicle_id_ == stored->vehicle_id()) {
        receivers.push_back(subscription);
      }
    }
    order = vehicle.delivery_order;
    ticket = order->next_ticket++;
  }
  // The copies are made without the hub lock, once per distinct mask; they are offered in acceptance order.
  std::map<int, FramePtr> stripped_by_mask;
  std::vector<std::pair<Subscription*, FramePtr>> offers;
  for (const auto& subscription : receivers) {
    const ChannelMask mask = subscription->channels_;
    if (!HasAnyChannel(*stored, mask)) continue;
    const int key = (mask.pose ? 1 : 0) | (mask.image ? 2 : 0) | (mask.cloud ? 4 : 0);
    auto [it, inserted] = stripped_by_mask.try_emplace(key);
    if (inserted) it->second = StripFrame(stored, mask);
    offers.emplace_back(subscription.get(), it->second);
  }
  uint64_t dropped = 0;
  {
    std::unique_lock<std::mutex> lock(order->mutex);
    order->turn.wait(lock, [&] { return order->now_serving == ticket; });
    for (auto& [subscription, frame] : offers) {
      if (subscription->Offer(std::move(frame))) ++dropped;
    }
    ++order->now_serving;
  }
  order->turn.notify_all();
  if (dropped > 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    vehicles_[stored->vehicle_id()].dropped += dropped;
  }
  return verdict;
}

absl::StatusOr<std::shared_ptr<Subscription>> FrameHub::Subscribe(const std::string& vehicle_id, ChannelMask channels,
                                                                  uint32_t queue_frames) {
  if (!vehicle_id.empty() && !IsValidVehicleId(vehicle_id)) {
    return absl::InvalidArgumentError(InvalidVehicleIdMessage(vehicle_id));
  }
  if (queue_frames > kMaxQueueFrames) {
    return absl::InvalidArgumentError(
        absl::StrCat("queue_frames ", queue_frames, " is above the limit of ", kMaxQueueFrames));
  }
  const uint32_t capacity = queue_frames == 0 ? options_.default_queue_frames : queue_frames;
  std::shared_ptr<Subscription> subscription(new Subscription(vehicle_id, channels, capacity));
  std::lock_guard<std::mutex> lock(mutex_);
  subscriptions_.push_back(subscription);
  return subscription;
}

void FrameHub::Unsubscribe(const std::shared_ptr<Subscription>& subscription) {
  subscription->Close();
  std::lock_guard<std::mutex> lock(mutex_);
  subscriptions_.erase(std::remove(subscriptions_.begin(), subscriptions_.end(), subscription), subscriptions_.end());
}

absl::StatusOr<FramePtr> FrameHub::Latest(const std::string& vehicle_id, ChannelMask channels) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end() || it->second.accepted == 0) {
    return absl::NotFoundError(absl::StrCat("vehicle '", vehicle_id, "' has published no accepted frame"));
  }
  const VehicleRecord& vehicle = it->second;
  FramePtr newest;
  for (const FramePtr& candidate : {channels.pose ? vehicle.latest_with_pose : nullptr,
                                    channels.image ? vehicle.latest_with_image : nullptr,
                                    channels.cloud ? vehicle.latest_with_cloud : nullptr}) {
    if (candidate != nullptr && (newest == nullptr || candidate->stamp_ns() > newest->stamp_ns())) newest = candidate;
  }
  if (newest == nullptr) {
    return absl::NotFoundError(absl::StrCat("vehicle '", vehicle_id, "' has published no frame with the ",
                                            ChannelNames(channels), " channel(s) asked for"));
  }
  return StripFrame(newest, channels);
}

void FrameHub::SetConnected(const std::string& vehicle_id, bool connected) {
  const auto now = Now();
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end()) {
    if (!connected) return;
    if (!options_.fleet.empty() && options_.fleet.count(vehicle_id) == 0) return;
    if (!IsValidVehicleId(vehicle_id)) return;
    if (!MakeRoomLocked(now)) return;
  }
  VehicleRecord& vehicle = vehicles_[vehicle_id];
  vehicle.last_heard = now;
  vehicle.connections += connected ? 1 : -1;
  if (vehicle.connections < 0) vehicle.connections = 0;
}

std::vector<v1::VehicleState> FrameHub::Vehicles() const {
  const auto now = Now();
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<v1::VehicleState> states;
  for (const auto& [vehicle_id, record] : vehicles_) {
    v1::VehicleState state;
    state.set_vehicle_id(vehicle_id);
    state.set_connected(record.connections > 0);
    state.set_last_stamp_ns(record.last_stamp_ns);
    size_t recent = 0;
    for (const auto& arrival : record.recent_arrivals) {
      if (now - arrival <= kRateWindow) ++recent;
    }
    state.set_frames_per_second(static_cast<double>(recent) / std::chrono::duration<double>(kRateWindow).count());
    state.set_accepted(record.accepted);
    state.set_rejected(record.rejected);
    state.set_late(record.late);
    state.set_dropped(record.dropped);
    states.push_back(std::move(state));
  }
  return states;
}

void FrameHub::CloseAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& subscription : subscriptions_) subscription->Close();
}

}  // namespace rackscan::sensing
