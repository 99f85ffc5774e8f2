// rackscan-sim as a real vehicle on loopback: its frames reach sensing and pass validation, and it keeps
// publishing across a sensing restart.

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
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

// The bytes that arrived on the established TCP connections to local port `port` and are not read yet (the
// rx_queue column of /proc/net/tcp and /proc/net/tcp6); nullopt when neither table can be read.
std::optional<int64_t> UnreadBytesOnPort(int port) {
  std::optional<int64_t> unread;
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream file(table);
    std::string line;
    if (!std::getline(file, line)) continue;  // the header
    unread = unread.value_or(0);
    while (std::getline(file, line)) {
      // sl local_address rem_address st tx_queue:rx_queue ..., addresses and queues in hex.
      std::istringstream fields(line);
      std::string slot, local, remote, state, queues;
      if (!(fields >> slot >> local >> remote >> state >> queues) || state != "01") continue;  // 01: ESTABLISHED
      const size_t port_at = local.rfind(':');
      const size_t rx_at = queues.find(':');
      if (port_at == std::string::npos || rx_at == std::string::npos) continue;
      if (std::stoi(local.substr(port_at + 1), nullptr, 16) != port) continue;
      *unread += std::stoll(queues.substr(rx_at + 1), nullptr, 16);
    }
  }
  return unread;
}

// Waits until the bytes not read on the connections to local port `port` are the same at two looks `interval`
// apart (nothing more arrives); false after `timeout`, or when /proc/net/tcp cannot be read.
bool WaitForUnreadBytesToStopGrowing(int port, std::chrono::milliseconds interval, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::optional<int64_t> previous = UnreadBytesOnPort(port);
  while (previous.has_value() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(interval);
    const std::optional<int64_t> unread = UnreadBytesOnPort(port);
    if (unread.has_value() && unread == previous) return true;
    previous = unread;
  }
  return false;
}

// The port of a "host:port" address.
int PortOf(const std::string& address) { return std::stoi(address.substr(address.rfind(':') + 1)); }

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
  {
    // Publishing: its frames reach sensing.
    std::atomic<int> frames{0};
    FrameSubscriber::Options options;
    options.address = ports.grpc_address;
    options.vehicle_id = "agv-1";
    FrameSubscriber subscriber(options, [&](const v1::Frame&, uint64_t) { ++frames; });
    subscriber.Start();
    ASSERT_TRUE(WaitFor([&] { return frames >= 3; }, std::chrono::seconds(30))) << frames;
    subscriber.Stop();
  }
  sensing_->Signal(SIGSTOP);
  // The frames fill the stream's window and Write() blocks: the bytes sensing has not read stop growing (the
  // simulator makes a frame in tens of milliseconds, so the same count half a second apart means it cannot send).
  ASSERT_TRUE(WaitForUnreadBytesToStopGrowing(PortOf(ports.grpc_address), std::chrono::milliseconds(500),
                                              std::chrono::seconds(20)))
      << "the bytes sent to the stopped sensing never stopped growing";
  sim->Signal(SIGTERM);
  const std::optional<int> exit_code = sim->WaitForExit(std::chrono::seconds(40));
  sensing_->Signal(SIGCONT);
  EXPECT_TRUE(exit_code.has_value()) << "rackscan-sim still runs 40 s after SIGTERM";
  EXPECT_EQ(exit_code.value_or(-1), 0) << "a stop on SIGTERM is a successful run";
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
