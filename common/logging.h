#ifndef RACKSCAN_COMMON_LOGGING_H_
#define RACKSCAN_COMMON_LOGGING_H_

// Logging: one line per event on stderr, stamped and tagged with the service name, through spdlog.
// Call InitLogging once at the top of main, before any thread logs.

#include <string>

#include <spdlog/spdlog.h>

namespace rackscan {

// Sets the default logger to a stderr logger named `service_name` with the pattern
// "2026-12-12T12:00:00.123Z sensing I message". `level` is one of trace, debug, info, warn, error; an unknown
// level falls back to info.
void InitLogging(const std::string& service_name, const std::string& level = "info");

// True for the level names InitLogging takes: trace, debug, info, warn, error (and off).
bool IsLogLevelName(const std::string& level);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_LOGGING_H_
