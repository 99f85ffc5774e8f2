// rackscan-wms and rackscan-operator as real binaries against a real rackscan-inventory-mapping (and
// rackscan-navigation when it is built) on ephemeral loopback ports: sessions, counts, export, end, the exit
// codes for a repeated end, an unknown session and a dead address, and the "is it running?" messages.

#include <sys/socket.h>
#include <netinet/in.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <optional>
#include <sstream>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/integration/command_stream_vehicle.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// A loopback address where nothing listens: a port the kernel just handed out and that is closed again.
std::string DeadAddress() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t length = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &length);
  const int port = ntohs(addr.sin_port);
  close(fd);
  return "127.0.0.1:" + std::to_string(port);
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// The first line of `text` that parses as a JSON object.
nlohmann::json FirstJsonLine(const std::string& text) {
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] != '{') continue;
    nlohmann::json parsed = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (parsed.is_object()) return parsed;
  }
  return nlohmann::json();
}

class ClientsIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("clients");
    const char* data = std::getenv("RACKSCAN_SHARED_DATA_DIR");
    const std::string models = std::string(data != nullptr ? data : "../shared/data") + "/models/yolo-fastest-1.1-coco";
    const std::string config = dir_ + "/inventory.pbtxt";
    // No sensing address: nothing is mapped, but every query works.
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir_
                          << "/inventory.ports\" shutdown_grace_s: 2 }\n"
                          << "database_path: \"" << dir_ << "/inventory.db\"\n"
                          << "detector: \"yolo:" << models << "/yolo-fastest-1.1.cfg:" << models
                          << "/yolo-fastest-1.1.weights\"\n";
    auto child = ChildProcess::Start(BinaryPath("rackscan-inventory-mapping"), {"--config", config},
                                     dir_ + "/inventory.log");
    ASSERT_TRUE(child.ok()) << child.status();
    inventory_.emplace(std::move(*child));
    auto ports = WaitForPortsFile(dir_ + "/inventory.ports", std::chrono::seconds(60));
    ASSERT_TRUE(ports.ok()) << ports.status();
    inventory_address_ = ports->grpc_address;
  }

  int Wms(std::vector<std::string> args, std::string* output) {
    args.insert(args.begin(), {"--address", inventory_address_, "--deadline_s", "10"});
    return RunCommand(BinaryPath("rackscan-wms"), args, output);
  }

  std::string dir_;
  std::string inventory_address_;
  std::optional<ChildProcess> inventory_;
};

TEST_F(ClientsIntegrationTest, WmsRunsASessionFromStartToEndWithTheDocumentedExitCodes) {
  std::string out;
  ASSERT_EQ(Wms({"--json", "start", "--warehouse", "main", "--zone", "A", "--vehicle", "agv-1"}, &out), 0) << out;
  const nlohmann::json started = FirstJsonLine(out);
  ASSERT_TRUE(started.contains("session")) << out;
  const std::string session = started["session"]["name"].get<std::string>();
  EXPECT_THAT(session, StartsWith("warehouses/main/sessions/"));

  // Without --warehouse, sessions lists warehouses/main.
  ASSERT_EQ(Wms({"sessions", "--json"}, &out), 0) << out;
  const nlohmann::json sessions = FirstJsonLine(out);
  ASSERT_TRUE(sessions.contains("sessions")) << out;
  bool listed = false;
  for (const auto& s : sessions["sessions"]) {
    if (s["name"] == session) {
      listed = true;
      EXPECT_EQ(s["state"], "open");
      EXPECT_EQ(s["zone"], "A");
    }
  }
  EXPECT_TRUE(listed) << out;

  ASSERT_EQ(Wms({"--json", "counts", "--session", session, "--group-by", "rack"}, &out), 0) << out;
  const nlohmann::json counts = FirstJsonLine(out);
  ASSERT_TRUE(counts.contains("total")) << out;
  EXPECT_EQ(counts["total"].get<uint64_t>(), 0u);

  ASSERT_EQ(Wms({"counts", "--session", session}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("total 0"));

  const std::string csv = dir_ + "/export.csv";
  ASSERT_EQ(Wms({"export", "--session", session, "--format", "csv", "--out", csv}, &out), 0) << out;
  std::ifstream file(csv);
  std::string header;
  std::getline(file, header);
  EXPECT_THAT(header, StartsWith("kind,id,location_code")) << header;

  ASSERT_EQ(Wms({"items", "--session", session, "--page-size", "5", "--json"}, &out), 0) << out;
  EXPECT_TRUE(FirstJsonLine(out)["items"].empty()) << out;

  // Discrepancies against the expected counts the WMS imported (until 2026-12-25 nothing could import them).
  EXPECT_EQ(Wms({"discrepancies", "--session", session}, &out), 5) << out;
  EXPECT_THAT(out, HasSubstr("no expected counts"));
  const std::string expected = dir_ + "/expected.csv";
  std::ofstream(expected) << "location_code,expected_count\nA-01-1-0,2\n";
  ASSERT_EQ(Wms({"import-expected", "--warehouse", "main", "--file", expected}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("stored the expected counts of 1 location(s) for warehouses/main"));
  ASSERT_EQ(Wms({"--json", "discrepancies", "--session", session}, &out), 0) << out;
  const nlohmann::json discrepancies = FirstJsonLine(out);
  ASSERT_EQ(discrepancies["discrepancies"].size(), 1u) << out;
  EXPECT_EQ(discrepancies["discrepancies"][0]["location_code"], "A-01-1-0");
  EXPECT_EQ(discrepancies["discrepancies"][0]["expected"], 2);
  std::ofstream(expected) << "location_code,expected_count\nA-01-1-0,-2\n";
  EXPECT_EQ(Wms({"import-expected", "--warehouse", "main", "--file", expected}, &out), 5) << out;
  EXPECT_THAT(out, HasSubstr("line 2"));

  const std::string png = dir_ + "/map.png";
  ASSERT_EQ(Wms({"render", "--session", session, "--out", png}, &out), 0) << out;
  std::ifstream png_file(png, std::ios::binary);
  std::string magic(8, '\0');
  png_file.read(magic.data(), 8);
  EXPECT_EQ(magic, std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(Wms({"render", "--session", session, "--out", png, "--pixels-per-metre", "-3"}, &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("--pixels-per-metre must be a positive number"));

  EXPECT_EQ(Wms({"delete", "--session", session}, &out), 5) << out;  // still open
  EXPECT_THAT(out, HasSubstr("end it before deleting it"));
  ASSERT_EQ(Wms({"end", "--session", session}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("ended " + session));

  EXPECT_EQ(Wms({"end", "--session", session}, &out), 5) << out;
  EXPECT_THAT(out, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_THAT(out, HasSubstr("already ended"));
  ASSERT_EQ(Wms({"delete", "--session", session}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("deleted " + session));
  EXPECT_EQ(Wms({"delete", "--session", session}, &out), 4) << out;  // gone
  EXPECT_THAT(out, HasSubstr("NOT_FOUND"));

  EXPECT_EQ(Wms({"counts", "--session", "warehouses/main/sessions/no-such-session"}, &out), 4) << out;
  EXPECT_THAT(out, HasSubstr("NOT_FOUND"));
}

TEST_F(ClientsIntegrationTest, WmsRejectsBadUsageWithExitCodeTwo) {
  std::string out;
  EXPECT_EQ(Wms({"counts"}, &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("counts needs --session"));
  EXPECT_EQ(Wms({"counts", "--session", "x", "--group-by", "shelf"}, &out), 2) << out;
  EXPECT_EQ(Wms({"frobnicate"}, &out), 2) << out;
  EXPECT_EQ(Wms({"render", "--session", "x"}, &out), 2) << out;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-wms"), {"sessions"}, &out), 2) << out;
  EXPECT_THAT(out, HasSubstr("--address"));
}

TEST(ClientsDeadServiceTest, WmsExitsThreeAndNamesTheServiceItCouldNotReach) {
  const std::string dead = DeadAddress();
  std::string out;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-wms"), {"--address", dead, "--deadline_s", "3", "sessions"}, &out), 3)
      << out;
  EXPECT_THAT(out, HasSubstr("inventory mapping at " + dead));
  EXPECT_THAT(out, HasSubstr("is rackscan-inventory-mapping running?"));
}

TEST(ClientsDeadServiceTest, OperatorStatusExitsThreeWhenNavigationIsDown) {
  const std::string dead = DeadAddress();
  std::string out;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-operator"), {"--navigation", dead, "--deadline_s", "3", "status"}, &out),
            3)
      << out;
  EXPECT_THAT(out, HasSubstr("navigation at " + dead + " is not reachable; is rackscan-navigation running?"));
}

TEST(ClientsDeadServiceTest, OperatorSayExitsThreeWhenSpeechIsDown) {
  const std::string dead = DeadAddress();
  std::string out;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-operator"),
                       {"--speech", dead, "--deadline_s", "3", "say", "--text", "start counting"}, &out),
            3)
      << out;
  EXPECT_THAT(out, HasSubstr("speech intent at " + dead + " is not reachable; is rackscan-speech-intent running?"));
}

TEST(ClientsNavigationTest, OperatorSetsExploreModeAndReadsItBackInStatus) {
  if (!Exists(BinaryPath("rackscan-navigation"))) GTEST_SKIP() << "rackscan-navigation is not built";
  const std::string dir = MakeTempDir("clients-nav");
  const std::string config = dir + "/navigation.pbtxt";
  // No sensing: the vehicle never moves (safety needs the lidar), but modes and status work.
  std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir
                        << "/navigation.ports\" shutdown_grace_s: 2 }\n"
                        << "policy: \"frontier\"\n";
  auto child = ChildProcess::Start(BinaryPath("rackscan-navigation"), {"--config", config}, dir + "/navigation.log");
  ASSERT_TRUE(child.ok()) << child.status();
  auto ports = WaitForPortsFile(dir + "/navigation.ports", std::chrono::seconds(30));
  ASSERT_TRUE(ports.ok()) << ports.status();
  // agv-1 is known to navigation by its open command stream, as a vehicle without sensing would be.
  auto stub = v1::NavigationService::NewStub(grpc::CreateChannel(ports->grpc_address, grpc::InsecureChannelCredentials()));
  CommandStreamVehicle vehicle;
  ASSERT_TRUE(vehicle.Join(stub.get(), "agv-1"));
  const std::vector<std::string> base = {"--navigation", ports->grpc_address, "--vehicle", "agv-1", "--deadline_s", "5"};
  auto run = [&](std::vector<std::string> extra, std::string* out) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    return RunCommand(BinaryPath("rackscan-operator"), args, out);
  };
  std::string out;
  ASSERT_EQ(run({"mode", "explore"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("agv-1 mode explore"));
  ASSERT_EQ(run({"status"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("mode=explore"));
  std::string json_out;
  std::vector<std::string> json_args = {"--navigation", ports->grpc_address, "--json", "status"};
  ASSERT_EQ(RunCommand(BinaryPath("rackscan-operator"), json_args, &json_out), 0) << json_out;
  EXPECT_EQ(FirstJsonLine(json_out)["mode"], "explore") << json_out;
  // --json after the subcommand too, as rackscan-wms takes it (until 2026-12-25 an unknown flag).
  ASSERT_EQ(run({"status", "--json"}, &json_out), 0) << json_out;
  EXPECT_EQ(FirstJsonLine(json_out)["mode"], "explore") << json_out;
  EXPECT_EQ(run({"move", "left", "--amount", "sideways"}, &out), 2) << out;
  ASSERT_EQ(run({"move", "forward", "--metres", "1"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("agv-1 moving forward"));
  ASSERT_EQ(run({"stop"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("stopped agv-1"));
  ASSERT_EQ(run({"status"}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("mode=stopped"));
  // A vehicle navigation has never heard of.
  EXPECT_EQ(run({"--vehicle", "agv-9", "status"}, &out), 4) << out;
  EXPECT_THAT(out, HasSubstr("NOT_FOUND"));
}

}  // namespace
}  // namespace rackscan::testing
