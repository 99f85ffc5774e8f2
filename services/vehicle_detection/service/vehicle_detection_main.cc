// rackscan-vehicle-detection [--config FILE]: dynamic vehicles around each observing vehicle
// (services/vehicle_detection/README.md, "Service").

#include "common/logging.h"
#include "common/sensing_client.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "services/vehicle_detection/service/vehicle_detection_service.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line = rackscan::ParseServiceCommandLine(
      argc, argv, "rackscan-vehicle-detection [--config FILE] [--listen HOST:PORT]");
  rackscan::InitLogging("vehicle-detection", command_line.log_level);
  auto loaded = rackscan::LoadServiceOptions<rackscan::v1::VehicleDetectionOptions>(command_line);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().ToString());
    return 2;
  }
  auto options = rackscan::vehicle_detection::ResolveServiceOptions(*loaded);
  if (!options.ok()) {
    spdlog::error("bad options: {}", options.status().ToString());
    return 2;
  }
  auto service = rackscan::vehicle_detection::VehicleDetectionService::Create(*options);
  if (!service.ok()) {
    spdlog::error("{}", service.status().ToString());
    return 1;
  }
  std::unique_ptr<rackscan::FrameSubscriber> subscriber;
  if (!options->disable_sensing()) {
    rackscan::FrameSubscriber::Options subscriber_options;
    subscriber_options.address = options->sensing_address();
    subscriber_options.channels = {rackscan::v1::CHANNEL_CLOUD, rackscan::v1::CHANNEL_POSE};
    rackscan::vehicle_detection::VehicleDetectionService* raw = service->get();
    subscriber = std::make_unique<rackscan::FrameSubscriber>(
        subscriber_options, [raw](const rackscan::v1::Frame& frame, uint64_t) { raw->OnFrame(frame); });
  }
  rackscan::ServerBootstrap bootstrap("vehicle-detection", options->server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&service, &subscriber] {
    (*service)->Shutdown();
    if (subscriber != nullptr) subscriber->Stop();
  });
  if (const absl::Status status = bootstrap.Start(); !status.ok()) {
    spdlog::error("{}", status.ToString());
    return 1;
  }
  if (subscriber != nullptr) {
    spdlog::info("subscribing to sensing at {}", options->sensing_address());
    subscriber->Start();
  }
  bootstrap.WaitForShutdown();
  if (subscriber != nullptr) subscriber->Stop();
  return 0;
}
