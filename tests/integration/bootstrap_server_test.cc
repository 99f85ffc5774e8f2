// Starts a real server built from common/ on an ephemeral loopback port and checks the runtime every service
// shares: health through rackscan-probe, reflection, the metrics endpoint, and a clean SIGTERM shutdown.

#include <signal.h>

#include <chrono>
#include <fstream>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;

class BootstrapServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("bootstrap");
    ports_file_ = dir_ + "/ports";
    const std::string config = dir_ + "/server.pbtxt";
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" metrics_address: \"127.0.0.1:0\" "
                             "shutdown_grace_s: 2 ports_file: \"" << ports_file_ << "\" }\n";
    auto child = ChildProcess::Start(BinaryPath("rackscan-bootstrap-test-server"), {"--config", config},
                                     dir_ + "/server.log");
    ASSERT_TRUE(child.ok()) << child.status();
    server_.emplace(std::move(*child));
    auto ports = WaitForPortsFile(ports_file_, std::chrono::seconds(20));
    ASSERT_TRUE(ports.ok()) << ports.status();
    ports_ = *ports;
  }

  std::string dir_;
  std::string ports_file_;
  std::optional<ChildProcess> server_;
  ServerPorts ports_;
};

TEST_F(BootstrapServerTest, ProbeSeesServing) {
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-probe"), {"--address", ports_.grpc_address}, &output), 0) << output;
  EXPECT_THAT(output, HasSubstr("SERVING"));
}

TEST_F(BootstrapServerTest, ProbeFailsForUnknownServiceAndUnreachableServer) {
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-probe"), {"--address", ports_.grpc_address, "--service", "no.Such"}), 1);
  // Port 1 on loopback has no listener.
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-probe"), {"--address", "127.0.0.1:1", "--timeout_s", "0.5"}), 3);
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-probe"), {}), 2);
}

TEST_F(BootstrapServerTest, ReflectionListsTheHealthService) {
  auto channel = grpc::CreateChannel(ports_.grpc_address, grpc::InsecureChannelCredentials());
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  ASSERT_TRUE(stream->Write(request));
  stream->WritesDone();
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  ASSERT_TRUE(stream->Read(&response));
  std::vector<std::string> names;
  for (const auto& service : response.list_services_response().service()) names.push_back(service.name());
  EXPECT_THAT(names, Contains("grpc.health.v1.Health"));
  EXPECT_THAT(names, Contains("grpc.reflection.v1alpha.ServerReflection"));
  while (stream->Read(&response)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(BootstrapServerTest, MetricsEndpointCountsHealthChecks) {
  ASSERT_EQ(RunCommand(BinaryPath("rackscan-probe"), {"--address", ports_.grpc_address}), 0);
  ASSERT_FALSE(ports_.metrics_address.empty());
  const size_t colon = ports_.metrics_address.rfind(':');
  httplib::Client client(ports_.metrics_address.substr(0, colon), std::stoi(ports_.metrics_address.substr(colon + 1)));
  client.set_connection_timeout(5);
  const auto result = client.Get("/metrics");
  ASSERT_TRUE(result) << "metrics endpoint did not answer";
  EXPECT_EQ(result->status, 200);
  EXPECT_THAT(result->body,
              HasSubstr("rackscan_rpc_requests_total{service=\"bootstrap-test\",method=\"/grpc.health.v1.Health/"
                        "Check\",code=\"OK\"}"));
  EXPECT_THAT(result->body, HasSubstr("rackscan_rpc_latency_seconds_bucket"));
}

// A second server on a port in use is refused at start (gRPC's default SO_REUSEPORT let it share the port).
TEST_F(BootstrapServerTest, ASecondServerOnAPortInUseIsRefused) {
  const std::string config = dir_ + "/second.pbtxt";
  std::ofstream(config) << "server { listen_address: \"" << ports_.grpc_address << "\" shutdown_grace_s: 1 }\n";
  std::string output;
  const int exit_code =
      RunCommand(BinaryPath("rackscan-bootstrap-test-server"), {"--config", config}, &output);
  EXPECT_NE(exit_code, 0) << output;
  EXPECT_THAT(output, HasSubstr("cannot listen"));
}

// Until 2026-12-25 an options file named without --config was thrown away and the server started on its
// defaults, a directory given as the file read as empty, and an unknown log level became info.
TEST_F(BootstrapServerTest, CommandLinesThatWouldBeIgnoredAreRefused) {
  const std::string config = dir_ + "/forgotten.pbtxt";
  std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" shutdown_grace_s: 1 }\n";
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-bootstrap-test-server"), {config}, &output), 2) << output;
  EXPECT_THAT(output, HasSubstr("--config"));
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-bootstrap-test-server"), {"--config", dir_}, &output), 2) << output;
  EXPECT_THAT(output, HasSubstr("not a regular file"));
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-bootstrap-test-server"), {"--config", config, "--log_level", "verbose"},
                       &output),
            2)
      << output;
  EXPECT_THAT(output, HasSubstr("verbose"));
}

TEST_F(BootstrapServerTest, SigtermExitsCleanlyWithinTheGracePeriod) {
  server_->Signal(SIGTERM);
  // Grace is 2 s; allow scheduling slack on a loaded machine.
  const std::optional<int> code = server_->WaitForExit(std::chrono::seconds(10));
  ASSERT_TRUE(code.has_value()) << "server did not exit after SIGTERM";
  EXPECT_EQ(*code, 0);
}

}  // namespace
}  // namespace rackscan::testing
