#include "common/service_main.h"

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"

ABSL_FLAG(std::string, config, "", "Text-format options file of this service.");
ABSL_FLAG(std::string, listen, "", "host:port to serve gRPC on (overrides server.listen_address).");
ABSL_FLAG(std::string, metrics, "", "host:port of the Prometheus endpoint (overrides server.metrics_address).");
ABSL_FLAG(std::string, ports_file, "", "File to write the bound ports to (overrides server.ports_file).");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn or error.");

namespace rackscan {

ServiceCommandLine ParseServiceCommandLine(int argc, char** argv, const std::string& usage) {
  absl::SetProgramUsageMessage(usage);
  absl::ParseCommandLine(argc, argv);
  return ServiceCommandLine{absl::GetFlag(FLAGS_config), absl::GetFlag(FLAGS_listen), absl::GetFlag(FLAGS_metrics),
                            absl::GetFlag(FLAGS_ports_file), absl::GetFlag(FLAGS_log_level)};
}

void ApplyServerOverrides(const ServiceCommandLine& command_line, v1::ServerOptions* server) {
  if (!command_line.listen_address.empty()) server->set_listen_address(command_line.listen_address);
  if (!command_line.metrics_address.empty()) server->set_metrics_address(command_line.metrics_address);
  if (!command_line.ports_file.empty()) server->set_ports_file(command_line.ports_file);
}

}  // namespace rackscan
