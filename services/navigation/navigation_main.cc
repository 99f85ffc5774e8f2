// rackscan-navigation [--config FILE]: drives the AGVs (services/navigation/README.md).

#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "services/navigation/navigation_service.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line =
      rackscan::ParseServiceCommandLine(argc, argv, "rackscan-navigation [--config FILE] [--listen HOST:PORT]");
  rackscan::InitLogging("navigation", command_line.log_level);
  auto loaded = rackscan::LoadServiceOptions<rackscan::v1::NavigationOptions>(command_line);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().ToString());
    return 2;
  }
  auto options = rackscan::navigation::ResolveNavigationOptions(*loaded);
  if (!options.ok()) {
    spdlog::error("bad options: {}", options.status().ToString());
    return 2;
  }
  auto service = rackscan::navigation::NavigationService::Create(*options);
  if (!service.ok()) {
    spdlog::error("{}", service.status().ToString());
    return 1;
  }
  rackscan::ServerBootstrap bootstrap("navigation", options->server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&service] { (*service)->Shutdown(); });
  if (const absl::Status status = bootstrap.Start(); !status.ok()) {
    spdlog::error("{}", status.ToString());
    return 1;
  }
  (*service)->Start();
  bootstrap.WaitForShutdown();
  return 0;
}
