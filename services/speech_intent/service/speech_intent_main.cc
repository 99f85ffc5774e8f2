// rackscan-speech-intent [--config FILE]: spoken and typed operator commands (services/speech_intent/README.md).

#include "common/logging.h"
#include "common/server_bootstrap.h"
#include "common/service_main.h"
#include "services/speech_intent/service/speech_intent_service.h"

int main(int argc, char** argv) {
  rackscan::ServerBootstrap::BlockTerminationSignals();
  const rackscan::ServiceCommandLine command_line =
      rackscan::ParseServiceCommandLine(argc, argv, "rackscan-speech-intent [--config FILE] [--listen HOST:PORT]");
  rackscan::InitLogging("speech-intent", command_line.log_level);
  auto loaded = rackscan::LoadServiceOptions<rackscan::v1::SpeechIntentOptions>(command_line);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().ToString());
    return 2;
  }
  auto options = rackscan::speech::ResolveSpeechIntentOptions(*loaded);
  if (!options.ok()) {
    spdlog::error("bad options: {}", options.status().ToString());
    return 2;
  }
  auto service = rackscan::speech::SpeechIntentService::Create(*options);
  if (!service.ok()) {
    spdlog::error("{}", service.status().ToString());
    return 1;
  }
  rackscan::ServerBootstrap bootstrap("speech-intent", options->server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&service] { (*service)->Shutdown(); });
  if (const absl::Status status = bootstrap.Start(); !status.ok()) {
    spdlog::error("{}", status.ToString());
    return 1;
  }
  bootstrap.WaitForShutdown();
  return 0;
}
