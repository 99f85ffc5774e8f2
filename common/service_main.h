#ifndef RACKSCAN_COMMON_SERVICE_MAIN_H_
#define RACKSCAN_COMMON_SERVICE_MAIN_H_

// The command line every service binary shares:
//   --config FILE        text-format options (the service's Options proto); defaults when absent
//   --listen HOST:PORT   overrides server.listen_address
//   --metrics HOST:PORT  overrides server.metrics_address
//   --ports_file FILE    overrides server.ports_file
//   --log_level LEVEL    trace, debug, info, warn, error
// A service's main: BlockTerminationSignals, ParseServiceCommandLine, LoadServiceOptions<Options>, validate,
// build the service, run a ServerBootstrap.

#include <string>

#include "absl/status/statusor.h"
#include "common/config_loader.h"
#include "rackscan/v1/service_options.pb.h"

namespace rackscan {

struct ServiceCommandLine {
  std::string config_path;
  std::string listen_address;
  std::string metrics_address;
  std::string ports_file;
  std::string log_level;
};

// Parses the flags above (absl flags; --help lists them) and returns them. Exits with code 2, saying why, for
// an argument that is no flag (an options file named without --config) and for an unknown log level.
ServiceCommandLine ParseServiceCommandLine(int argc, char** argv, const std::string& usage);

// Applies the command-line overrides to server options.
void ApplyServerOverrides(const ServiceCommandLine& command_line, v1::ServerOptions* server);

// Loads the options file named by --config (or default options when there is none) and applies the overrides.
// `Options` is a service options proto with a `server` field of type rackscan.v1.ServerOptions.
template <typename Options>
absl::StatusOr<Options> LoadServiceOptions(const ServiceCommandLine& command_line) {
  Options options;
  if (!command_line.config_path.empty()) {
    absl::Status status = LoadTextOptionsFile(command_line.config_path, &options);
    if (!status.ok()) return status;
  }
  ApplyServerOverrides(command_line, options.mutable_server());
  return options;
}

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_SERVICE_MAIN_H_
