#ifndef RACKSCAN_CLIENTS_CLI_COMMON_CLI_COMMON_H_
#define RACKSCAN_CLIENTS_CLI_COMMON_CLI_COMMON_H_

// Shared pieces of the rackscan command-line clients (rackscan-wms, rackscan-operator): a small flag parser
// with subcommands, the exit-code contract, per-call deadlines, actionable messages for failed RPCs and
// plain-text tables. No network code lives here beyond reading a grpc::Status.

#include <chrono>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"

namespace rackscan::cli {

// The exit codes every rackscan client uses.
enum ExitCode : int {
  kExitOk = 0,
  kExitOther = 1,
  kExitUsage = 2,
  // The service is unreachable or the call's deadline passed.
  kExitUnavailable = 3,
  kExitNotFound = 4,
  // INVALID_ARGUMENT, FAILED_PRECONDITION, OUT_OF_RANGE or ALREADY_EXISTS from the service.
  kExitInvalid = 5,
};

// The exit code for a finished RPC; kExitOk for an OK status.
int ExitCodeFor(const grpc::Status& status);

// Flags and positional words of one command line segment. `--name value`, `--name=value` and (for boolean
// flags) `--name` are accepted; a value flag may repeat. Parsing stops at the first positional word when
// `stop_at_positional` is set so that global flags and a subcommand's own flags can be parsed separately.
struct ParsedArgs {
  std::map<std::string, std::vector<std::string>> values;
  std::set<std::string> booleans;
  // Positional words in order; with stop_at_positional, everything from the first one on.
  std::vector<std::string> positionals;

  bool Has(const std::string& name) const { return values.count(name) > 0 || booleans.count(name) > 0; }
  // The last value of `name`, or `fallback` when it was not given.
  std::string Get(const std::string& name, const std::string& fallback = "") const;
  // Every value of a repeated flag, in order.
  std::vector<std::string> GetAll(const std::string& name) const;
};

// INVALID_ARGUMENT naming the offending word for an unknown flag, a value flag without a value or a value given
// to a boolean flag.
absl::StatusOr<ParsedArgs> ParseArgs(const std::vector<std::string>& args, const std::set<std::string>& value_flags,
                                     const std::set<std::string>& boolean_flags, bool stop_at_positional);

// The longest time a flag may give, seconds (about 11.6 days): every deadline and interval of the tools lies
// within it, and far beyond it a time point overflows the system clock.
inline constexpr double kMaxFlagSeconds = 1e6;

// A number of seconds in (0, kMaxFlagSeconds] from text; INVALID_ARGUMENT otherwise.
absl::StatusOr<double> ParsePositiveSeconds(const std::string& flag, const std::string& text);

// `seconds` from now (clamped to 0..kMaxFlagSeconds), for grpc::ClientContext::set_deadline and waits.
std::chrono::system_clock::time_point DeadlineIn(double seconds);

// Where a client talks to: "navigation" at "127.0.0.1:50054", served by binary "rackscan-navigation".
struct Endpoint {
  std::string service;
  std::string address;
  std::string binary;
};

// One line a person can act on, e.g. "navigation at 127.0.0.1:50054 is not reachable; is rackscan-navigation
// running? (failed to connect to all addresses)", or for other codes "inventory at ...: NOT_FOUND: session x
// not found".
std::string DescribeRpcError(const Endpoint& endpoint, const grpc::Status& status);

// grpc::StatusCode as its canonical upper-case name ("NOT_FOUND").
std::string StatusCodeName(grpc::StatusCode code);

// Left-aligned columns separated by two spaces, a header row and a dashed rule; rows shorter than the header
// are padded with empty cells.
std::string FormatTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);

// Seconds since the Unix epoch as RFC 3339 UTC ("2026-12-12T14:05:55Z"); "" for 0.
std::string FormatUnixSeconds(int64_t seconds);

}  // namespace rackscan::cli

#endif  // RACKSCAN_CLIENTS_CLI_COMMON_CLI_COMMON_H_
