#ifndef RACKSCAN_COMMON_LOGGING_H_
#define RACKSCAN_COMMON_LOGGING_H_

// Logging: one line per event on stderr, stamped and tagged with the service name, through spdlog.
// Call InitLogging once at the top of main, before any thread logs.

#include <atomic>
#include <cstdint>
#include <string>

#include <spdlog/spdlog.h>

namespace rackscan {

// Sets the default logger to a stderr logger named `service_name` with the pattern
// "2026-12-12T12:00:00.123Z sensing I message". `level` is one of trace, debug, info, warn, error; an unknown
// level falls back to info.
void InitLogging(const std::string& service_name, const std::string& level = "info");

// True for the level names InitLogging takes: trace, debug, info, warn, error (and off).
bool IsLogLevelName(const std::string& level);

// For a line that could come once per frame (10 Hz per vehicle): Count() is true for the first event and then
// every `every`-th, and gives how many there have been, for the line to say. Thread-safe.
class EveryNthEvent {
 public:
  explicit EveryNthEvent(uint64_t every) : every_(every < 1 ? 1 : every) {}
  bool Count(uint64_t* events_so_far) {
    const uint64_t n = events_.fetch_add(1, std::memory_order_relaxed) + 1;
    *events_so_far = n;
    return (n - 1) % every_ == 0;
  }

 private:
  const uint64_t every_;
  std::atomic<uint64_t> events_{0};
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_LOGGING_H_
