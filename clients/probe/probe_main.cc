// rackscan-probe --address HOST:PORT [--service NAME] [--timeout_s S]
// Exits 0 only when the server's gRPC health service reports SERVING for NAME (empty: the whole server).
// Exit codes: 0 SERVING, 1 NOT_SERVING or unknown service, 2 usage, 3 unreachable or deadline exceeded.

#include <chrono>
#include <iostream>

#include <grpcpp/grpcpp.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "common/client_channel.h"
#include "grpc/health/v1/health.grpc.pb.h"

ABSL_FLAG(std::string, address, "", "host:port of the server to probe.");
ABSL_FLAG(std::string, service, "", "Service name to check, e.g. rackscan.v1.SensingService; empty = server.");
ABSL_FLAG(double, timeout_s, 2.0, "Deadline of the check, seconds.");

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage("rackscan-probe --address HOST:PORT [--service NAME] [--timeout_s S]");
  absl::ParseCommandLine(argc, argv);
  const std::string address = absl::GetFlag(FLAGS_address);
  const double timeout_s = absl::GetFlag(FLAGS_timeout_s);
  if (address.empty() || !(timeout_s > 0)) {
    std::cerr << "rackscan-probe: --address HOST:PORT is required and --timeout_s must be positive\n";
    return 2;
  }
  auto channel = rackscan::CreateClientChannel(address);
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::duration_cast<std::chrono::system_clock::duration>(
                           std::chrono::duration<double>(timeout_s)));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(absl::GetFlag(FLAGS_service));
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    std::cerr << "rackscan-probe: " << address << ": " << status.error_message() << " (code "
              << status.error_code() << ")\n";
    return status.error_code() == grpc::NOT_FOUND ? 1 : 3;
  }
  const std::string name = grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
  std::cout << address << " " << (request.service().empty() ? "(server)" : request.service()) << " " << name << "\n";
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
}
