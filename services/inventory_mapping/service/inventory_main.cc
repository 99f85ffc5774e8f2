// rackscan-inventory-mapping [--config FILE]: the 3D map creator, count sessions in SQLite and the WMS API
// (services/inventory_mapping/README.md).

#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "services/inventory_mapping/service/inventory_service.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line = rackscan::ParseServiceCommandLine(
      argc, argv, "rackscan-inventory-mapping [--config FILE] [--listen HOST:PORT]");
  rackscan::InitLogging("inventory-mapping", command_line.log_level);
  auto loaded = rackscan::LoadServiceOptions<rackscan::v1::InventoryMappingOptions>(command_line);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().ToString());
    return 2;
  }
  auto options = rackscan::inventory::ResolveInventoryMappingOptions(*loaded);
  if (!options.ok()) {
    spdlog::error("bad options: {}", options.status().ToString());
    return 2;
  }
  spdlog::info("map thresholds: Tt {} Td {} Tp {}; detector {}", options->tracking_threshold(),
               options->detection_threshold(), options->position_preset(), options->detector());
  auto service = rackscan::inventory::InventoryMappingService::Create(*options);
  if (!service.ok()) {
    spdlog::error("{}", service.status().ToString());
    return 1;
  }
  rackscan::ServerBootstrap bootstrap("inventory-mapping", options->server());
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
