#include "clients/cli_common/cli_common.h"

#include <algorithm>
#include <cmath>
#include <ctime>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace rackscan::cli {

int ExitCodeFor(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::OK: return kExitOk;
    case grpc::UNAVAILABLE:
    case grpc::DEADLINE_EXCEEDED: return kExitUnavailable;
    case grpc::NOT_FOUND: return kExitNotFound;
    case grpc::INVALID_ARGUMENT:
    case grpc::FAILED_PRECONDITION:
    case grpc::OUT_OF_RANGE:
    case grpc::ALREADY_EXISTS: return kExitInvalid;
    default: return kExitOther;
  }
}

std::string ParsedArgs::Get(const std::string& name, const std::string& fallback) const {
  auto it = values.find(name);
  return it == values.end() || it->second.empty() ? fallback : it->second.back();
}

std::vector<std::string> ParsedArgs::GetAll(const std::string& name) const {
  auto it = values.find(name);
  return it == values.end() ? std::vector<std::string>{} : it->second;
}

absl::StatusOr<ParsedArgs> ParseArgs(const std::vector<std::string>& args, const std::set<std::string>& value_flags,
                                     const std::set<std::string>& boolean_flags, bool stop_at_positional) {
  ParsedArgs parsed;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& word = args[i];
    if (word.size() < 3 || word.compare(0, 2, "--") != 0) {
      if (stop_at_positional) {
        parsed.positionals.assign(args.begin() + static_cast<std::ptrdiff_t>(i), args.end());
        return parsed;
      }
      parsed.positionals.push_back(word);
      continue;
    }
    std::string name = word.substr(2);
    std::string value;
    bool has_inline_value = false;
    if (const size_t eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_inline_value = true;
    }
    if (boolean_flags.count(name) > 0) {
      if (has_inline_value) return absl::InvalidArgumentError(absl::StrCat("--", name, " takes no value"));
      parsed.booleans.insert(name);
      continue;
    }
    if (value_flags.count(name) == 0) return absl::InvalidArgumentError(absl::StrCat("unknown flag --", name));
    if (!has_inline_value) {
      if (i + 1 >= args.size()) return absl::InvalidArgumentError(absl::StrCat("--", name, " needs a value"));
      value = args[++i];
    }
    parsed.values[name].push_back(value);
  }
  return parsed;
}

absl::StatusOr<double> ParsePositiveSeconds(const std::string& flag, const std::string& text) {
  double seconds = 0;
  if (!absl::SimpleAtod(text, &seconds) || !std::isfinite(seconds) || seconds <= 0 || seconds > kMaxFlagSeconds) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, " must be a number of seconds in (0, ", kMaxFlagSeconds,
                                                   "], got '", text, "'"));
  }
  return seconds;
}

std::chrono::system_clock::time_point DeadlineIn(double seconds) {
  // Saturated: 1e10 s overflowed the clock's nanoseconds into a time in the past, and a wait until then
  // returned at once (`status --watch --interval_s 1e10` polled navigation thousands of times a second).
  const double bounded_s = std::clamp(seconds, 0.0, kMaxFlagSeconds);
  return std::chrono::system_clock::now() +
         std::chrono::duration_cast<std::chrono::system_clock::duration>(std::chrono::duration<double>(bounded_s));
}

std::string StatusCodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::OK: return "OK";
    case grpc::CANCELLED: return "CANCELLED";
    case grpc::UNKNOWN: return "UNKNOWN";
    case grpc::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND: return "NOT_FOUND";
    case grpc::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::UNAUTHENTICATED: return "UNAUTHENTICATED";
    case grpc::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::ABORTED: return "ABORTED";
    case grpc::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::INTERNAL: return "INTERNAL";
    case grpc::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::DATA_LOSS: return "DATA_LOSS";
    default: return absl::StrCat("CODE_", static_cast<int>(code));
  }
}

std::string DescribeRpcError(const Endpoint& endpoint, const grpc::Status& status) {
  const std::string where = absl::StrCat(endpoint.service, " at ", endpoint.address);
  switch (status.error_code()) {
    case grpc::UNAVAILABLE:
      return absl::StrCat(where, " is not reachable; is ", endpoint.binary, " running? (", status.error_message(),
                          ")");
    case grpc::DEADLINE_EXCEEDED:
      return absl::StrCat(where, " did not answer before the deadline; is ", endpoint.binary,
                          " running and healthy? (raise --deadline_s for slow calls)");
    case grpc::UNIMPLEMENTED:
      return absl::StrCat(where, " does not implement this call; is the address really ", endpoint.binary, "? (",
                          status.error_message(), ")");
    default:
      return absl::StrCat(where, ": ", StatusCodeName(status.error_code()), ": ", status.error_message());
  }
}

std::string FormatTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths(header.size(), 0);
  for (size_t c = 0; c < header.size(); ++c) widths[c] = header[c].size();
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size() && c < widths.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out;
    for (size_t c = 0; c < widths.size(); ++c) {
      const std::string cell = c < cells.size() ? cells[c] : "";
      if (c + 1 == widths.size()) {
        absl::StrAppend(&out, cell);
      } else {
        absl::StrAppend(&out, cell, std::string(widths[c] - cell.size() + 2, ' '));
      }
    }
    return absl::StrCat(out, "\n");
  };
  std::string out = line(header);
  std::vector<std::string> rule;
  for (size_t width : widths) rule.push_back(std::string(width, '-'));
  absl::StrAppend(&out, line(rule));
  for (const auto& row : rows) absl::StrAppend(&out, line(row));
  return out;
}

std::string FormatUnixSeconds(int64_t seconds) {
  if (seconds == 0) return "";
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm utc{};
  gmtime_r(&t, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buffer;
}

}  // namespace rackscan::cli
