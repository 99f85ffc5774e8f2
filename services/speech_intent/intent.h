#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_H_

// The operator commands the speech library understands, with their slots, as plain values shared by the text
// parser, the recognizer and (later) the gRPC adapter and the dispatcher.

#include <map>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace rackscan::speech {

enum class IntentType {
  kNone,        // Nothing understood, or rejected as out of grammar / low confidence.
  kStartCount,  // Start an inventory count session. Slot: zone (optional, "1".."9" or "A".."F").
  kStopCount,   // End the inventory count session.
  kExplore,     // Start autonomous (RL) exploration.
  kMove,        // Manual move. Slots: direction (forward|backward|left|right) and either
                // amount (little|normal|lot) or metres (decimal number, metres).
  kStop,        // Stop the vehicle now. Highest priority; accepted at a lower confidence than the others.
  kStatus,      // Report progress ("how many boxes").
  kCancel,      // Cancel the last command that is still running.
};

// Slot names, as used in manifests and by the dispatcher.
inline constexpr absl::string_view kSlotDirection = "direction";
inline constexpr absl::string_view kSlotAmount = "amount";
inline constexpr absl::string_view kSlotMetres = "metres";
inline constexpr absl::string_view kSlotZone = "zone";

// "NONE", "START_COUNT", "STOP_COUNT", "EXPLORE", "MOVE", "STOP", "STATUS", "CANCEL".
std::string IntentTypeName(IntentType type);
// The inverse of IntentTypeName (case-insensitive); INVALID_ARGUMENT for anything else.
absl::StatusOr<IntentType> ParseIntentType(absl::string_view name);

using Slots = std::map<std::string, std::string>;

// "name=value;name=value" in name order; "" for no slots.
std::string FormatSlots(const Slots& slots);
// The inverse of FormatSlots. Accepts "" and "-" for no slots; INVALID_ARGUMENT for a pair without '=' or a
// repeated name.
absl::StatusOr<Slots> ParseSlots(absl::string_view text);

struct Intent {
  IntentType type = IntentType::kNone;
  Slots slots;
  // 0..1. For typed text 1 when the whole text matched a command. For speech see RecognizerOptions.
  double confidence = 0.0;
  // The words the intent was parsed from, lower case and normalised ("two metres", not "2 m").
  std::string transcript;
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_INTENT_H_
