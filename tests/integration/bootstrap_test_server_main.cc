// rackscan-bootstrap-test-server: a server with only the common parts (health, reflection, metrics,
// graceful shutdown), for the foundation's integration test. It serves no rackscan service.

#include <iostream>

#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "rackscan/v1/service_options.pb.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line = rackscan::ParseServiceCommandLine(
      argc, argv, "rackscan-bootstrap-test-server [--config FILE] [--listen HOST:PORT] [--metrics HOST:PORT]");
  rackscan::InitLogging("bootstrap-test", command_line.log_level);
  auto options = rackscan::LoadServiceOptions<rackscan::v1::BootstrapTestServerOptions>(command_line);
  if (!options.ok()) {
    spdlog::error("{}", options.status().ToString());
    return 2;
  }
  rackscan::ServerBootstrap bootstrap("bootstrap-test", options->server());
  if (const absl::Status status = bootstrap.Start(); !status.ok()) {
    spdlog::error("{}", status.ToString());
    return 1;
  }
  bootstrap.WaitForShutdown();
  return 0;
}
