// rackscan-sensing as a real binary on loopback: reconnecting subscribers, slow and fast subscribers,
// record and replay, malformed frames on a live stream, and error codes.

#include <signal.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include <gmock/gmock.h>
#include <google/protobuf/util/message_differencer.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "common/sensing_client.h"
#include "services/sensing/test_frames.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::HasSubstr;
using sensing::MakeTestFrame;
using sensing::TestFrameSpec;

v1::Frame Frame(int64_t stamp, const std::string& vehicle = "agv-1", uint32_t points = 2048) {
  TestFrameSpec spec;
  spec.vehicle_id = vehicle;
  spec.stamp_ns = stamp;
  spec.sequence = static_cast<uint64_t>(stamp);
  spec.points = points;
  spec.image_width = 64;
  spec.image_height = 48;
  spec.seed = static_cast<uint64_t>(stamp);
  return MakeTestFrame(spec);
}

template <typename Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (predicate()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return predicate();
}

auto In(int seconds) { return std::chrono::system_clock::now() + std::chrono::seconds(seconds); }

class SensingIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = MakeTempDir("sensing"); }

  // Starts sensing with extra config lines; listen "127.0.0.1:0" unless `address` is given.
  ServerPorts StartSensing(const std::string& extra_config = "", const std::string& address = "127.0.0.1:0") {
    const std::string ports_file = dir_ + "/ports" + std::to_string(++starts_);
    const std::string config = dir_ + "/sensing" + std::to_string(starts_) + ".pbtxt";
    std::ofstream(config) << "server { listen_address: \"" << address << "\" shutdown_grace_s: " << shutdown_grace_s_
                          << " ports_file: \""
                          << ports_file << "\" }\n"
                          << extra_config;
    auto child = ChildProcess::Start(BinaryPath("rackscan-sensing"), {"--config", config}, dir_ + "/sensing.log");
    EXPECT_TRUE(child.ok()) << child.status();
    sensing_.emplace(std::move(*child));
    auto ports = WaitForPortsFile(ports_file, std::chrono::seconds(20));
    EXPECT_TRUE(ports.ok()) << ports.status();
    return ports.ok() ? *ports : ServerPorts();
  }

  void StopSensing() {
    sensing_->Signal(SIGTERM);
    ASSERT_EQ(sensing_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  }

  std::string dir_;
  int starts_ = 0;
  int shutdown_grace_s_ = 2;  // of the next StartSensing
  std::optional<ChildProcess> sensing_;
};

ReconnectOptions FastReconnect() {
  ReconnectOptions options;
  options.initial_backoff = std::chrono::milliseconds(20);
  options.max_backoff = std::chrono::milliseconds(200);
  options.jitter_seed = 7;
  return options;
}

TEST_F(SensingIntegrationTest, SubscriberReconnectsAfterSensingRestarts) {
  const ServerPorts ports = StartSensing();
  std::atomic<int64_t> last_stamp{0};
  FrameSubscriber::Options options;
  options.address = ports.grpc_address;
  options.reconnect = FastReconnect();
  FrameSubscriber subscriber(options, [&](const v1::Frame& frame, uint64_t) { last_stamp = frame.stamp_ns(); });
  subscriber.Start();
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() == 1; }, std::chrono::seconds(10)));
  {
    FramePublisher publisher(ports.grpc_address, FastReconnect());
    ASSERT_TRUE(publisher.Publish(Frame(1), In(10)).ok());
    ASSERT_TRUE(publisher.Close().ok());
  }
  ASSERT_TRUE(WaitFor([&] { return last_stamp == 1; }, std::chrono::seconds(10)));

  StopSensing();
  // Same port, new process: the subscriber must find it again by itself.
  StartSensing("", ports.grpc_address);
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() == 2; }, std::chrono::seconds(20)));
  FramePublisher publisher(ports.grpc_address, FastReconnect());
  ASSERT_TRUE(publisher.Publish(Frame(2), In(10)).ok());
  ASSERT_TRUE(publisher.Close().ok());
  EXPECT_TRUE(WaitFor([&] { return last_stamp == 2; }, std::chrono::seconds(10)));
  subscriber.Stop();
}

// gRPC's clients take 4 MiB by default; sensing accepts frames far larger (max_points 524288, 64 MiB messages).
// Before the subscribers' channels took any size, such a frame was acknowledged to its publisher and then ended
// every subscriber's stream with "Received message larger than max".
TEST_F(SensingIntegrationTest, AFrameOverFourMebibytesReachesItsSubscriber) {
  const ServerPorts ports = StartSensing();
  std::atomic<int64_t> last_stamp{0};
  std::atomic<int> points{0};
  FrameSubscriber::Options options;
  options.address = ports.grpc_address;
  options.reconnect = FastReconnect();
  FrameSubscriber subscriber(options, [&](const v1::Frame& frame, uint64_t) {
    points = static_cast<int>(frame.cloud().point_count());
    last_stamp = frame.stamp_ns();
  });
  subscriber.Start();
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() == 1; }, std::chrono::seconds(10)));
  constexpr uint32_t kPoints = 300000;
  const v1::Frame big = Frame(1, "agv-1", kPoints);
  ASSERT_GT(big.ByteSizeLong(), size_t{4} << 20);
  FramePublisher publisher(ports.grpc_address, FastReconnect());
  ASSERT_TRUE(publisher.Publish(big, In(10)).ok());
  ASSERT_TRUE(publisher.Close().ok());
  EXPECT_EQ(publisher.rejected(), 0u);
  ASSERT_TRUE(WaitFor([&] { return last_stamp == 1; }, std::chrono::seconds(10)));
  EXPECT_EQ(points, static_cast<int>(kPoints));
  EXPECT_EQ(subscriber.connections(), 1u);
  subscriber.Stop();
}

TEST_F(SensingIntegrationTest, SlowSubscriberDropsButFastOneDoesNot) {
  const ServerPorts ports = StartSensing();
  std::atomic<uint64_t> fast_frames{0};
  std::atomic<uint64_t> slow_frames{0};
  FrameSubscriber::Options fast_options;
  fast_options.address = ports.grpc_address;
  fast_options.queue_frames = 256;
  FrameSubscriber fast(fast_options, [&](const v1::Frame&, uint64_t) { ++fast_frames; });
  FrameSubscriber::Options slow_options = fast_options;
  slow_options.queue_frames = 2;
  FrameSubscriber slow(slow_options, [&](const v1::Frame&, uint64_t) {
    ++slow_frames;
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  });
  fast.Start();
  slow.Start();
  ASSERT_TRUE(WaitFor([&] { return fast.connections() == 1 && slow.connections() == 1; }, std::chrono::seconds(10)));
  constexpr int kFrames = 60;
  // 1 MB frames: 60 MB is far more than gRPC's transport buffers can hold for the slow reader, so its
  // server-side queue must overflow (with small frames the transport could absorb them all).
  constexpr uint32_t kPointsPerFrame = 65536;
  FramePublisher publisher(ports.grpc_address, FastReconnect());
  for (int i = 1; i <= kFrames; ++i) ASSERT_TRUE(publisher.Publish(Frame(i, "agv-1", kPointsPerFrame), In(10)).ok());
  ASSERT_TRUE(publisher.Close().ok());
  EXPECT_EQ(publisher.rejected(), 0u);
  ASSERT_TRUE(WaitFor([&] { return fast_frames == kFrames; }, std::chrono::seconds(20)));
  ASSERT_TRUE(WaitFor([&] { return slow_frames + slow.frames_dropped() == kFrames; }, std::chrono::seconds(20)));
  EXPECT_EQ(fast.frames_dropped(), 0u);
  EXPECT_GT(slow.frames_dropped(), 0u);
  fast.Stop();
  slow.Stop();
}

TEST_F(SensingIntegrationTest, ReplayOfARecordedLogGivesTheSameFrames) {
  const std::string log = dir_ + "/recorded.rscnlog";
  ServerPorts ports = StartSensing("record_path: \"" + log + "\"\n");
  std::vector<v1::Frame> sent;
  {
    FramePublisher publisher(ports.grpc_address, FastReconnect());
    for (int i = 1; i <= 8; ++i) {
      sent.push_back(Frame(i * 100));
      ASSERT_TRUE(publisher.Publish(sent.back(), In(10)).ok());
    }
    ASSERT_TRUE(publisher.Close().ok());
  }
  StopSensing();

  ports = StartSensing();
  std::mutex mutex;
  std::vector<v1::Frame> received;
  FrameSubscriber::Options options;
  options.address = ports.grpc_address;
  options.queue_frames = 64;
  FrameSubscriber subscriber(options, [&](const v1::Frame& frame, uint64_t) {
    std::lock_guard<std::mutex> lock(mutex);
    received.push_back(frame);
  });
  subscriber.Start();
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() == 1; }, std::chrono::seconds(10)));
  std::string output;
  ASSERT_EQ(RunCommand(BinaryPath("rackscan-replay"), {"--log", log, "--sensing", ports.grpc_address, "--speed", "0"},
                       &output),
            0)
      << output;
  EXPECT_THAT(output, HasSubstr("replayed 8 frames"));
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return received.size() == sent.size();
  }, std::chrono::seconds(10)));
  subscriber.Stop();
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(received[i], sent[i])) << "frame " << i;
  }
}

TEST_F(SensingIntegrationTest, MalformedFramesAreRejectedOnALiveStreamAndErrorsHaveTheRightCodes) {
  const ServerPorts ports = StartSensing("fleet: \"agv-1\"\n");
  std::mutex mutex;
  std::vector<v1::PublishFramesResponse> acks;
  {
    FramePublisher publisher(ports.grpc_address, FastReconnect(), [&](const v1::PublishFramesResponse& ack) {
      std::lock_guard<std::mutex> lock(mutex);
      acks.push_back(ack);
    });
    v1::Frame bad = Frame(1);
    bad.mutable_cloud()->mutable_data()->resize(5);
    ASSERT_TRUE(publisher.Publish(bad, In(10)).ok());
    ASSERT_TRUE(publisher.Publish(Frame(2, "agv-7"), In(10)).ok());
    ASSERT_TRUE(publisher.Publish(Frame(3), In(10)).ok());
    ASSERT_TRUE(publisher.Publish(Frame(3), In(10)).ok());
    ASSERT_TRUE(publisher.Close().ok());
  }
  ASSERT_EQ(acks.size(), 4u);
  EXPECT_EQ(acks[0].rejection(), v1::FRAME_REJECTION_MALFORMED_CLOUD);
  EXPECT_THAT(acks[0].reason(), HasSubstr("bytes"));
  EXPECT_EQ(acks[1].rejection(), v1::FRAME_REJECTION_UNKNOWN_VEHICLE);
  EXPECT_TRUE(acks[2].accepted());
  EXPECT_EQ(acks[3].rejection(), v1::FRAME_REJECTION_LATE_STAMP);

  auto stub = v1::SensingService::NewStub(grpc::CreateChannel(ports.grpc_address, grpc::InsecureChannelCredentials()));
  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetLatestRequest request;
    request.set_vehicle_id("agv-1");
    v1::GetLatestResponse response;
    ASSERT_TRUE(stub->GetLatest(&context, request, &response).ok());
    EXPECT_EQ(response.frame().stamp_ns(), 3);
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetLatestRequest request;
    request.set_vehicle_id("agv-2");
    v1::GetLatestResponse response;
    const grpc::Status status = stub->GetLatest(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::NOT_FOUND);
    EXPECT_THAT(status.error_message(), HasSubstr("vehicle 'agv-2' has published no accepted frame"));
  }
  {
    // A vehicle id that sensing would never admit is malformed, not merely unknown: the caller is told the
    // rule it breaks.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetLatestRequest request;
    request.set_vehicle_id("AGV 1");
    v1::GetLatestResponse response;
    const grpc::Status status = stub->GetLatest(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("vehicle id 'AGV 1' must be 1..63 lowercase letters"));
    EXPECT_FALSE(response.has_frame());
  }
  {
    // A channel that does not exist could never be found.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::GetLatestRequest request;
    request.set_vehicle_id("agv-1");
    request.add_channels(static_cast<v1::Channel>(42));
    v1::GetLatestResponse response;
    const grpc::Status status = stub->GetLatest(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("42"));
  }
  {
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::ListVehiclesRequest request;
    request.set_page_size(100000);
    v1::ListVehiclesResponse response;
    const grpc::Status status = stub->ListVehicles(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("page_size must be in 0..1000"));
  }
  {
    // A page token sensing never issued (its tokens are vehicle ids) is refused, not taken as the first page.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::ListVehiclesRequest request;
    request.set_page_token("not a token/");
    v1::ListVehiclesResponse response;
    const grpc::Status status = stub->ListVehicles(&context, request, &response);
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("page_token is not one this service issued"));
    EXPECT_EQ(response.vehicles_size(), 0);
  }
  {
    // A subscription to no known channel would never deliver a frame.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::SubscribeRequest request;
    request.add_channels(v1::CHANNEL_UNSPECIFIED);
    auto reader = stub->Subscribe(&context, request);
    v1::SubscribeResponse response;
    EXPECT_FALSE(reader->Read(&response));
    const grpc::Status status = reader->Finish();
    EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("channels: 0 is not POSE, IMAGE or CLOUD"));
  }
  {
    // The refused requests changed nothing: still the one vehicle (a malformed id did not become one), with the
    // same counts.
    grpc::ClientContext context;
    context.set_deadline(In(5));
    v1::ListVehiclesResponse response;
    ASSERT_TRUE(stub->ListVehicles(&context, v1::ListVehiclesRequest(), &response).ok());
    ASSERT_EQ(response.vehicles_size(), 1);
    EXPECT_EQ(response.vehicles(0).accepted(), 1u);
    EXPECT_EQ(response.vehicles(0).rejected(), 2u);
    EXPECT_EQ(response.vehicles(0).late(), 1u);
  }
  // Still serving after all of that.
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-probe"), {"--address", ports.grpc_address}), 0);
}

// SIGTERM while a vehicle publishes a frame every 100 ms: sensing cancels the publisher's stream and exits,
// well within a 60 s grace period. Until 2026-12-25 the stream held every shutdown for the whole grace period,
// and frames were still taken after the subscribers had been closed.
TEST_F(SensingIntegrationTest, ShutdownDoesNotWaitForAPublisher) {
  shutdown_grace_s_ = 60;  // a shutdown that waited for the stream would outlast the 30 s the test waits
  const ServerPorts ports = StartSensing();
  std::atomic<int> acks{0};
  std::atomic<bool> stop{false};
  FramePublisher publisher(ports.grpc_address, FastReconnect(), [&](const v1::PublishFramesResponse&) { ++acks; });
  std::thread vehicle([&] {
    for (int64_t stamp = 1; !stop; ++stamp) {
      (void)publisher.Publish(Frame(stamp), In(1));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  ASSERT_TRUE(WaitFor([&] { return acks.load() >= 3; }, std::chrono::seconds(10)));
  sensing_->Signal(SIGTERM);
  const std::optional<int> exit_code = sensing_->WaitForExit(std::chrono::seconds(30));
  stop = true;
  vehicle.join();
  EXPECT_EQ(exit_code.value_or(-1), 0) << "no exit within 30 s of SIGTERM: the shutdown waited for the publisher";
}

// The same with a publisher that sent one frame and then waits with its stream open: the stream is cancelled
// while its handler waits for the next frame, and sensing exits.
TEST_F(SensingIntegrationTest, ShutdownDoesNotWaitForAnIdlePublisher) {
  shutdown_grace_s_ = 60;  // a shutdown that waited for the stream would outlast the 30 s the test waits
  const ServerPorts ports = StartSensing();
  std::atomic<int> acks{0};
  FramePublisher publisher(ports.grpc_address, FastReconnect(), [&](const v1::PublishFramesResponse&) { ++acks; });
  ASSERT_TRUE(publisher.Publish(Frame(1), In(10)).ok());
  ASSERT_TRUE(WaitFor([&] { return acks.load() >= 1; }, std::chrono::seconds(10)));
  sensing_->Signal(SIGTERM);
  EXPECT_EQ(sensing_->WaitForExit(std::chrono::seconds(30)).value_or(-1), 0)
      << "no exit within 30 s of SIGTERM: the shutdown waited for the idle publisher";
}

TEST_F(SensingIntegrationTest, BadConfigStopsStartupAndNamesTheField) {
  const std::string config = dir_ + "/bad.pbtxt";
  std::ofstream(config) << "default_queue_frames: 99999\n";
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sensing"), {"--config", config}, &output), 2);
  EXPECT_THAT(output, HasSubstr("default_queue_frames"));
  std::ofstream(config) << "server { listen_adress: \"x\" }\n";
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sensing"), {"--config", config}, &output), 2);
  EXPECT_THAT(output, HasSubstr("listen_adress"));
  // Until 2026-12-25 these were accepted: no coordinate bound at all, and images of 4294967295 px a side.
  std::ofstream(config) << "max_abs_coordinate_m: inf\n";
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sensing"), {"--config", config}, &output), 2);
  EXPECT_THAT(output, HasSubstr("max_abs_coordinate_m"));
  std::ofstream(config) << "max_image_width: 4294967295\n";
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sensing"), {"--config", config}, &output), 2);
  EXPECT_THAT(output, HasSubstr("max_image_width"));
}

}  // namespace
}  // namespace rackscan::testing
