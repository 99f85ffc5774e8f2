// rackscan-sensing [--config FILE]: the one door for vehicle data (services/sensing/README.md).

#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "services/sensing/sensing_service.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line =
      rackscan::ParseServiceCommandLine(argc, argv, "rackscan-sensing [--config FILE] [--listen HOST:PORT]");
  rackscan::InitLogging("sensing", command_line.log_level);
  auto loaded = rackscan::LoadServiceOptions<rackscan::v1::SensingOptions>(command_line);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().ToString());
    return 2;
  }
  auto options = rackscan::sensing::ResolveSensingOptions(*loaded);
  if (!options.ok()) {
    spdlog::error("bad options: {}", options.status().ToString());
    return 2;
  }
  rackscan::sensing::FrameHub hub(rackscan::sensing::ToHubOptions(*options));
  auto service = rackscan::sensing::SensingService::Create(*options, &hub);
  if (!service.ok()) {
    spdlog::error("{}", service.status().ToString());
    return 1;
  }
  rackscan::ServerBootstrap bootstrap("sensing", options->server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&service] { (*service)->Shutdown(); });
  if (const absl::Status status = bootstrap.Start(); !status.ok()) {
    spdlog::error("{}", status.ToString());
    return 1;
  }
  bootstrap.WaitForShutdown();
  return 0;
}
