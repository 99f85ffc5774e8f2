#include "common/service_main.h"

#include <cstdlib>
#include <iostream>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "common/logging.h"

ABSL_FLAG(std::string, config, "", "Text-format options file of this service.");
ABSL_FLAG(std::string, listen, "", "host:port to serve gRPC on (overrides server.listen_address).");
ABSL_FLAG(std::string, metrics, "", "host:port of the Prometheus endpoint (overrides server.metrics_address).");
ABSL_FLAG(std::string, ports_file, "", "File to write the bound ports to (overrides server.ports_file).");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn or error.");

namespace rackscan {

ServiceCommandLine ParseServiceCommandLine(int argc, char** argv, const std::string& usage) {
  absl::SetProgramUsageMessage(usage);
  const std::vector<char*> positional = absl::ParseCommandLine(argc, argv);
  if (positional.size() > 1) {
    // A file named without --config would otherwise be thrown away and the service started on defaults.
    std::cerr << positional[0] << ": unexpected argument '" << positional[1]
              << "' (options files are given with --config FILE; --help lists the flags)\n";
    std::exit(2);
  }
  const std::string log_level = absl::GetFlag(FLAGS_log_level);
  if (!IsLogLevelName(log_level)) {
    std::cerr << positional[0] << ": --log_level '" << log_level << "' is not trace, debug, info, warn or error\n";
    std::exit(2);
  }
  return ServiceCommandLine{absl::GetFlag(FLAGS_config), absl::GetFlag(FLAGS_listen), absl::GetFlag(FLAGS_metrics),
                            absl::GetFlag(FLAGS_ports_file), log_level};
}

void ApplyServerOverrides(const ServiceCommandLine& command_line, v1::ServerOptions* server) {
  if (!command_line.listen_address.empty()) server->set_listen_address(command_line.listen_address);
  if (!command_line.metrics_address.empty()) server->set_metrics_address(command_line.metrics_address);
  if (!command_line.ports_file.empty()) server->set_ports_file(command_line.ports_file);
}

}  // namespace rackscan
