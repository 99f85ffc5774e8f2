// rackscan-sim as a real vehicle on loopback: its frames reach sensing and pass validation, and it keeps
// publishing across a sensing restart.

#include <signal.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/sensing_client.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

template <typename Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (predicate()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return predicate();
}

class SimVehicleTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = MakeTempDir("simvehicle"); }

  // Starts sensing on `address`, with `extra_args` (e.g. --config FILE) after the address flags.
  ServerPorts StartSensing(const std::string& address, const std::vector<std::string>& extra_args = {}) {
    const std::string ports_file = dir_ + "/ports" + std::to_string(++starts_);
    std::vector<std::string> args = {"--listen", address, "--ports_file", ports_file};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    auto child = ChildProcess::Start(BinaryPath("rackscan-sensing"), args, dir_ + "/sensing.log");
    EXPECT_TRUE(child.ok());
    sensing_.emplace(std::move(*child));
    auto ports = WaitForPortsFile(ports_file, std::chrono::seconds(20));
    EXPECT_TRUE(ports.ok()) << ports.status();
    return ports.ok() ? *ports : ServerPorts();
  }

  std::string dir_;
  int starts_ = 0;
  std::optional<ChildProcess> sensing_;
};

TEST_F(SimVehicleTest, PublishesValidFramesAndGroundTruth) {
  const ServerPorts ports = StartSensing("127.0.0.1:0");
  std::atomic<int> complete_frames{0};
  std::atomic<int> bad_frames{0};
  FrameSubscriber::Options options;
  options.address = ports.grpc_address;
  options.vehicle_id = "agv-1";
  options.queue_frames = 128;
  FrameSubscriber subscriber(options, [&](const v1::Frame& frame, uint64_t) {
    const bool ok = frame.has_pose() && DecodeCloud(frame.cloud()).ok() && DecodeImage(frame.image()).ok() &&
                    frame.camera().fx() > 0;
    ok ? ++complete_frames : ++bad_frames;
  });
  subscriber.Start();
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() == 1; }, std::chrono::seconds(10)));
  const std::string truth = dir_ + "/truth.json";
  std::string output;
  ASSERT_EQ(RunCommand(BinaryPath("rackscan-sim"),
                       {"--sensing", ports.grpc_address, "--route", "--duration_s", "1.5", "--speed_factor", "0",
                        "--warehouse", "small", "--seed", "5", "--truth_out", truth},
                       &output),
            0)
      << output;
  EXPECT_TRUE(WaitFor([&] { return complete_frames >= 14; }, std::chrono::seconds(20))) << complete_frames;
  subscriber.Stop();
  EXPECT_EQ(bad_frames, 0);
  std::ifstream file(truth);
  const nlohmann::json json = nlohmann::json::parse(file, nullptr, false);
  ASSERT_FALSE(json.is_discarded());
  EXPECT_FALSE(json["boxes"].empty());
}

// Until 2026-12-25 `--vehicle AGV` ran and exited 0 while sensing refused every frame, and `--speed_factor
// 1e-9` slept between steps for years, deaf to SIGTERM.
TEST_F(SimVehicleTest, RefusesFlagsItCannotHonourAndFailsWhenSensingRefusesItsFrames) {
  const ServerPorts ports = StartSensing("127.0.0.1:0");
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sim"), {"--sensing", ports.grpc_address, "--vehicle", "AGV",
                                                    "--warehouse", "small", "--duration_s", "0.2"},
                       &output),
            2)
      << output;
  EXPECT_THAT(output, ::testing::HasSubstr("AGV-1"));
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sim"), {"--sensing", ports.grpc_address, "--speed_factor", "1e-9",
                                                    "--warehouse", "small", "--duration_s", "0.2"},
                       &output),
            2)
      << output;
  EXPECT_THAT(output, ::testing::HasSubstr("--speed_factor"));
  // Sensing of a fleet without agv-1 refuses every frame: the run has failed.
  sensing_->Signal(SIGTERM);
  ASSERT_EQ(sensing_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  const std::string config = dir_ + "/fleet.pbtxt";
  std::ofstream(config) << "fleet: \"agv-9\"\n";
  const ServerPorts fleet_ports = StartSensing("127.0.0.1:0", {"--config", config});
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-sim"), {"--sensing", fleet_ports.grpc_address, "--speed_factor", "0",
                                                    "--warehouse", "small", "--duration_s", "0.3"},
                       &output),
            1)
      << output;
  EXPECT_THAT(output, ::testing::HasSubstr("rejected by sensing"));
  sensing_->Signal(SIGTERM);
  EXPECT_EQ(sensing_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

// Sensing stopped (SIGSTOP: the connection stays up, nothing answers) while the simulator publishes, then
// SIGTERM to the simulator: its blocked write fails once the channel's keepalive goes unanswered (10 + 5 s), and
// it exits. Until 2026-12-25 it stayed in Write() for as long as sensing was stopped (38 s and more in review).
TEST_F(SimVehicleTest, ExitsOnSigtermWhileSensingIsStopped) {
  const ServerPorts ports = StartSensing("127.0.0.1:0");
  auto sim = ChildProcess::Start(BinaryPath("rackscan-sim"),
                                 {"--sensing", ports.grpc_address, "--route", "--speed_factor", "0", "--warehouse",
                                  "small", "--seed", "5"},
                                 dir_ + "/sim.log");
  ASSERT_TRUE(sim.ok()) << sim.status();
  std::this_thread::sleep_for(std::chrono::seconds(2));  // publishing
  sensing_->Signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the frames fill the stream's window; Write() blocks
  sim->Signal(SIGTERM);
  const std::optional<int> exit_code = sim->WaitForExit(std::chrono::seconds(40));
  sensing_->Signal(SIGCONT);
  EXPECT_TRUE(exit_code.has_value()) << "rackscan-sim still runs 40 s after SIGTERM";
  if (!exit_code.has_value()) sim->Signal(SIGKILL);
  sensing_->Signal(SIGTERM);
  EXPECT_EQ(sensing_->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
}

TEST_F(SimVehicleTest, KeepsPublishingAcrossASensingRestart) {
  ServerPorts ports = StartSensing("127.0.0.1:0");
  std::atomic<int> frames{0};
  FrameSubscriber::Options options;
  options.address = ports.grpc_address;
  options.queue_frames = 64;
  options.reconnect.initial_backoff = std::chrono::milliseconds(20);
  options.reconnect.max_backoff = std::chrono::milliseconds(200);
  FrameSubscriber subscriber(options, [&](const v1::Frame&, uint64_t) { ++frames; });
  subscriber.Start();
  auto sim = ChildProcess::Start(BinaryPath("rackscan-sim"),
                                 {"--sensing", ports.grpc_address, "--route", "--speed_factor", "1", "--warehouse",
                                  "small", "--seed", "6"},
                                 dir_ + "/sim.log");
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE(WaitFor([&] { return frames >= 3; }, std::chrono::seconds(30)));
  sensing_->Signal(SIGTERM);
  ASSERT_TRUE(sensing_->WaitForExit(std::chrono::seconds(15)).has_value());
  StartSensing(ports.grpc_address);
  ASSERT_TRUE(WaitFor([&] { return subscriber.connections() >= 2; }, std::chrono::seconds(20)));
  const int before = frames;
  EXPECT_TRUE(WaitFor([&] { return frames >= before + 3; }, std::chrono::seconds(30)));
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->WaitForExit(std::chrono::seconds(15)).value_or(-1), 0);
  subscriber.Stop();
}

}  // namespace
}  // namespace rackscan::testing
