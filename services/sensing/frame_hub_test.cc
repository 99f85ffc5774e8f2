#include "services/sensing/frame_hub.h"

#include <algorithm>
#include <atomic>
#include <functional>
#include <limits>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "services/sensing/test_frames.h"

namespace rackscan::sensing {
namespace {

using ::testing::HasSubstr;

v1::Frame FrameAt(int64_t stamp_ns, const std::string& vehicle = "agv-1") {
  TestFrameSpec spec;
  spec.vehicle_id = vehicle;
  spec.stamp_ns = stamp_ns;
  spec.sequence = static_cast<uint64_t>(stamp_ns);
  spec.points = 16;
  spec.image_width = 16;
  spec.image_height = 12;
  return MakeTestFrame(spec);
}

TEST(FrameHubTest, RejectsAndCountsLateStamps) {
  FrameHub hub({});
  EXPECT_TRUE(hub.Publish(FrameAt(10)).accepted);
  const FrameVerdict same = hub.Publish(FrameAt(10));
  EXPECT_FALSE(same.accepted);
  EXPECT_EQ(same.rejection, v1::FRAME_REJECTION_LATE_STAMP);
  EXPECT_FALSE(hub.Publish(FrameAt(5)).accepted);
  EXPECT_TRUE(hub.Publish(FrameAt(11)).accepted);
  // Stamps are per vehicle: another vehicle may start lower.
  EXPECT_TRUE(hub.Publish(FrameAt(1, "agv-2")).accepted);
  const auto vehicles = hub.Vehicles();
  ASSERT_EQ(vehicles.size(), 2u);
  EXPECT_EQ(vehicles[0].vehicle_id(), "agv-1");
  EXPECT_EQ(vehicles[0].accepted(), 2u);
  EXPECT_EQ(vehicles[0].late(), 2u);
  EXPECT_EQ(vehicles[0].rejected(), 2u);
  EXPECT_EQ(vehicles[0].last_stamp_ns(), 11);
}

TEST(FrameHubTest, AStampFarBehindTheLastIsTheClockStartingAgain) {
  FrameHub hub({});
  constexpr int64_t kSecondNs = 1000000000;
  constexpr int64_t kLastNs = std::numeric_limits<int64_t>::max();
  const auto publish = [&hub](int64_t stamp_ns) {
    v1::Frame frame = FrameAt(stamp_ns);
    frame.clear_pose();  // the test frame's position grows with its stamp
    return hub.Publish(std::move(frame)).accepted;
  };
  EXPECT_TRUE(publish(kLastNs));
  // Within a minute of the last stamp a frame is late; further behind, the clock started again.
  EXPECT_FALSE(publish(kLastNs - 59 * kSecondNs));
  EXPECT_TRUE(publish(5 * kSecondNs));
  EXPECT_FALSE(publish(5 * kSecondNs));
  EXPECT_TRUE(publish(6 * kSecondNs));
}

TEST(FrameHubTest, WithoutAFleetListItKeepsAtMost256Vehicles) {
  FrameHub hub({});
  for (int i = 0; i < 256; ++i) ASSERT_TRUE(hub.Publish(FrameAt(1, "agv-" + std::to_string(i))).accepted) << i;
  const FrameVerdict refused = hub.Publish(FrameAt(1, "agv-256"));
  EXPECT_EQ(refused.rejection, v1::FRAME_REJECTION_UNKNOWN_VEHICLE);
  EXPECT_THAT(refused.reason, HasSubstr("fleet"));
  EXPECT_TRUE(hub.Publish(FrameAt(2, "agv-7")).accepted);  // the known ones go on
  EXPECT_EQ(hub.Vehicles().size(), 256u);
}

TEST(FrameHubTest, SlowSubscriberLosesOldestFramesAndIsToldHowMany) {
  FrameHub hub({});
  auto slow = hub.Subscribe("agv-1", ChannelMask(), 2);
  auto fast = hub.Subscribe("", ChannelMask(), 16);
  ASSERT_TRUE(slow.ok() && fast.ok());
  for (int64_t stamp = 1; stamp <= 5; ++stamp) {
    ASSERT_TRUE(hub.Publish(FrameAt(stamp)).accepted);
    // The fast subscriber keeps up.
    auto delivery = (*fast)->Next(std::chrono::milliseconds(100));
    ASSERT_TRUE(delivery.has_value());
    EXPECT_EQ(delivery->frame->stamp_ns(), stamp);
    EXPECT_EQ(delivery->dropped_since_last, 0u);
  }
  auto first = (*slow)->Next(std::chrono::milliseconds(100));
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->frame->stamp_ns(), 4);  // frames 1..3 were dropped, oldest first
  EXPECT_EQ(first->dropped_since_last, 3u);
  auto second = (*slow)->Next(std::chrono::milliseconds(100));
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->frame->stamp_ns(), 5);
  EXPECT_EQ(second->dropped_since_last, 0u);
  EXPECT_EQ((*slow)->dropped_total(), 3u);
  EXPECT_EQ((*fast)->dropped_total(), 0u);
  EXPECT_EQ(hub.Vehicles()[0].dropped(), 3u);
}

TEST(FrameHubTest, SubscribersGetOnlyTheirVehicleAndChannels) {
  FrameHub hub({});
  ChannelMask pose_only{true, false, false};
  auto poses = hub.Subscribe("agv-2", pose_only, 4);
  ASSERT_TRUE(poses.ok());
  ASSERT_TRUE(hub.Publish(FrameAt(1, "agv-1")).accepted);
  ASSERT_TRUE(hub.Publish(FrameAt(2, "agv-2")).accepted);
  auto delivery = (*poses)->Next(std::chrono::milliseconds(100));
  ASSERT_TRUE(delivery.has_value());
  EXPECT_EQ(delivery->frame->vehicle_id(), "agv-2");
  EXPECT_TRUE(delivery->frame->has_pose());
  EXPECT_FALSE(delivery->frame->has_image());
  EXPECT_FALSE(delivery->frame->has_cloud());
  EXPECT_FALSE((*poses)->Next(std::chrono::milliseconds(10)).has_value());
}

TEST(FrameHubTest, LatestAndFleetList) {
  FrameHubOptions options;
  options.fleet = {"agv-1"};
  FrameHub hub(options);
  EXPECT_EQ(hub.Latest("agv-1", ChannelMask()).status().code(), absl::StatusCode::kNotFound);
  const FrameVerdict stranger = hub.Publish(FrameAt(1, "agv-9"));
  EXPECT_EQ(stranger.rejection, v1::FRAME_REJECTION_UNKNOWN_VEHICLE);
  EXPECT_THAT(stranger.reason, HasSubstr("fleet"));
  ASSERT_TRUE(hub.Publish(FrameAt(3)).accepted);
  auto latest = hub.Latest("agv-1", ChannelMask{false, false, true});
  ASSERT_TRUE(latest.ok());
  EXPECT_EQ((*latest)->stamp_ns(), 3);
  EXPECT_TRUE((*latest)->has_cloud());
  EXPECT_FALSE((*latest)->has_image());
  // The fleet vehicle is listed; the stranger never is.
  const auto vehicles = hub.Vehicles();
  ASSERT_EQ(vehicles.size(), 1u);
  EXPECT_EQ(vehicles[0].vehicle_id(), "agv-1");
}

TEST(FrameHubTest, LatestFindsTheNewestFrameWithTheChannelsAskedFor) {
  FrameHub hub(FrameHubOptions{});
  // The lidars' frame, then a camera frame without a cloud (a vehicle that sends them apart).
  ASSERT_TRUE(hub.Publish(FrameAt(3)).accepted);
  v1::Frame camera_only = FrameAt(5);
  camera_only.clear_cloud();
  camera_only.clear_lidars();
  ASSERT_TRUE(hub.Publish(camera_only).accepted);
  auto cloud = hub.Latest("agv-1", ChannelMask{false, false, true});
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_EQ((*cloud)->stamp_ns(), 3);
  EXPECT_TRUE((*cloud)->has_cloud());
  auto image = hub.Latest("agv-1", ChannelMask{false, true, false});
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ((*image)->stamp_ns(), 5);
  auto everything = hub.Latest("agv-1", ChannelMask());
  ASSERT_TRUE(everything.ok()) << everything.status();
  EXPECT_EQ((*everything)->stamp_ns(), 5);
  EXPECT_FALSE((*everything)->has_cloud());

  // A vehicle that never sent an image has none to give.
  v1::Frame lidar_only = FrameAt(7, "agv-2");
  lidar_only.clear_image();
  lidar_only.clear_camera();
  ASSERT_TRUE(hub.Publish(lidar_only).accepted);
  auto none = hub.Latest("agv-2", ChannelMask{false, true, false});
  EXPECT_EQ(none.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(none.status().message(), HasSubstr("image"));
}

TEST(FrameHubTest, RejectsAbsurdQueueAndWakesOnClose) {
  FrameHub hub({});
  EXPECT_EQ(hub.Subscribe("agv-1", ChannelMask(), 5000).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(hub.Subscribe("Bad Id", ChannelMask(), 1).status().code(), absl::StatusCode::kInvalidArgument);
  auto subscription = hub.Subscribe("agv-1", ChannelMask(), 1);
  ASSERT_TRUE(subscription.ok());
  hub.CloseAll();
  EXPECT_FALSE((*subscription)->Next(std::chrono::seconds(5)).has_value());
  EXPECT_TRUE((*subscription)->closed());
}

TEST(FrameHubTest, QueueMemoryIsBoundedUnderAFlood) {
  FrameHub hub({});
  auto subscription = hub.Subscribe("agv-1", ChannelMask(), 3);
  ASSERT_TRUE(subscription.ok());
  for (int64_t stamp = 1; stamp <= 200; ++stamp) ASSERT_TRUE(hub.Publish(FrameAt(stamp)).accepted);
  int delivered = 0;
  while ((*subscription)->Next(std::chrono::milliseconds(1)).has_value()) ++delivered;
  EXPECT_EQ(delivered, 3);
  EXPECT_EQ((*subscription)->dropped_total(), 197u);
}

// Two streams of one vehicle publishing at once (a reconnect overlapping the old stream, or two publishers):
// its subscribers get the accepted frames in the order the hub accepted them, so stamps only grow. Until
// 2026-12-25 the frames were handed out after the hub's lock was let go, and a later frame could overtake an
// earlier one (found in review).
TEST(FrameHubTest, OneVehiclesFramesReachSubscribersInTheOrderTheyWereAccepted) {
  FrameHub hub({});
  ChannelMask pose_only;
  pose_only.image = false;
  pose_only.cloud = false;
  auto whole = hub.Subscribe("agv-1", ChannelMask(), 1000);
  auto poses = hub.Subscribe("agv-1", pose_only, 1000);
  ASSERT_TRUE(whole.ok());
  ASSERT_TRUE(poses.ok());
  constexpr int kFramesPerPublisher = 3000;
  std::atomic<int64_t> next_stamp{1};
  const auto publish = [&] {
    for (int i = 0; i < kFramesPerPublisher; ++i) (void)hub.Publish(FrameAt(next_stamp++));
  };
  std::atomic<bool> publishing{true};
  std::vector<int64_t> whole_stamps, pose_stamps;
  const auto drain_once = [&] {
    while (auto delivery = (*whole)->Next(std::chrono::milliseconds(0))) {
      whole_stamps.push_back(delivery->frame->stamp_ns());
    }
    while (auto delivery = (*poses)->Next(std::chrono::milliseconds(0))) {
      pose_stamps.push_back(delivery->frame->stamp_ns());
    }
  };
  std::thread drain([&] {
    while (publishing) drain_once();
    drain_once();  // what came after the last look
  });
  std::thread first(publish), second(publish);
  first.join();
  second.join();
  publishing = false;
  drain.join();
  ASSERT_GT(whole_stamps.size(), 100u);
  EXPECT_TRUE(std::is_sorted(whole_stamps.begin(), whole_stamps.end(), std::less_equal<int64_t>()));
  EXPECT_TRUE(std::is_sorted(pose_stamps.begin(), pose_stamps.end(), std::less_equal<int64_t>()));
  EXPECT_EQ(whole_stamps.size() + (*whole)->dropped_total(), hub.Vehicles()[0].accepted());
}

// Without a fleet list and with 256 vehicles known, a new vehicle takes the place of the one silent longest,
// once that one has been silent for 5 minutes, unless it has a publisher stream open: one that is connected is
// never forgotten however long it says nothing. The hub's clock is the test's, so no time is waited for.
TEST(FrameHubTest, WithoutAFleetListANewVehicleTakesThePlaceOfTheOneSilentLongest) {
  using ::testing::Contains;
  using ::testing::Not;
  std::chrono::steady_clock::time_point now;
  FrameHubOptions options;
  options.clock = [&now] { return now; };
  FrameHub hub(options);
  const auto known_ids = [&hub] {
    std::vector<std::string> ids;
    for (const v1::VehicleState& state : hub.Vehicles()) ids.push_back(state.vehicle_id());
    return ids;
  };
  // agv-0 opens two publisher streams and closes one: it is still connected, and silent the longest.
  hub.SetConnected("agv-0", true);
  hub.SetConnected("agv-0", true);
  hub.SetConnected("agv-0", false);
  ASSERT_TRUE(hub.Publish(FrameAt(1, "agv-0")).accepted);
  // agv-1 .. agv-255 are last heard from 1 .. 255 s after it, and none of them is connected.
  for (int i = 1; i < 256; ++i) {
    now += std::chrono::seconds(1);
    ASSERT_TRUE(hub.Publish(FrameAt(1, "agv-" + std::to_string(i))).accepted) << i;
  }
  const auto agv_1_heard = std::chrono::steady_clock::time_point() + std::chrono::seconds(1);

  // Just short of 5 minutes after agv-1 was last heard from, no vehicle may go yet.
  now = agv_1_heard + std::chrono::minutes(5) - std::chrono::nanoseconds(1);
  const FrameVerdict too_soon = hub.Publish(FrameAt(1, "agv-256"));
  EXPECT_EQ(too_soon.rejection, v1::FRAME_REJECTION_UNKNOWN_VEHICLE);
  EXPECT_THAT(too_soon.reason, HasSubstr("silent for 300 s"));
  EXPECT_THAT(known_ids(), Not(Contains("agv-256")));

  // Past 5 minutes, agv-256 takes agv-1's place; agv-0, silent longer but connected, stays.
  now = agv_1_heard + std::chrono::minutes(5) + std::chrono::seconds(1);
  EXPECT_TRUE(hub.Publish(FrameAt(1, "agv-256")).accepted);
  std::vector<std::string> ids = known_ids();
  EXPECT_EQ(ids.size(), 256u);
  EXPECT_THAT(ids, Contains("agv-256"));
  EXPECT_THAT(ids, Not(Contains("agv-1")));
  EXPECT_THAT(ids, Contains("agv-0"));
  EXPECT_THAT(ids, Contains("agv-2"));
  ASSERT_FALSE(hub.Vehicles().empty());
  EXPECT_EQ(hub.Vehicles()[0].vehicle_id(), "agv-0");
  EXPECT_TRUE(hub.Vehicles()[0].connected());

  // The next new vehicle takes the place of the next silent longest, agv-2 (heard from at 2 s).
  now += std::chrono::seconds(1);
  EXPECT_TRUE(hub.Publish(FrameAt(1, "agv-257")).accepted);
  ids = known_ids();
  EXPECT_EQ(ids.size(), 256u);
  EXPECT_THAT(ids, Contains("agv-257"));
  EXPECT_THAT(ids, Not(Contains("agv-2")));
  EXPECT_THAT(ids, Contains("agv-0"));
  EXPECT_THAT(ids, Contains("agv-3"));
  // A forgotten vehicle's frames are gone with it.
  EXPECT_EQ(hub.Latest("agv-1", ChannelMask()).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace rackscan::sensing
