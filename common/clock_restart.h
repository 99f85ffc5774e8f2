#ifndef RACKSCAN_COMMON_CLOCK_RESTART_H_
#define RACKSCAN_COMMON_CLOCK_RESTART_H_

// When a vehicle's stamps go back far enough to be its clock starting again (a restarted simulator, a replay
// from its start, or a last stamp that was wrong), not a late frame. Sensing admits such a frame, and every
// consumer that orders a vehicle's frames by stamp takes it the same way.

#include <cstdint>

namespace rackscan {

// How far before a vehicle's last stamp a new one must be to be a clock restart, ns.
inline constexpr int64_t kClockRestartNs = int64_t{60} * 1000000000;

// True when `stamp_ns` is more than kClockRestartNs before `last_stamp_ns` (stamps are positive).
inline bool IsClockRestart(int64_t stamp_ns, int64_t last_stamp_ns) {
  return stamp_ns < last_stamp_ns - kClockRestartNs;
}

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_CLOCK_RESTART_H_
