#include "services/speech_intent/intent.h"

#include <array>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace rackscan::speech {
namespace {

constexpr std::array<std::pair<IntentType, absl::string_view>, 8> kIntentNames = {{
    {IntentType::kNone, "NONE"},
    {IntentType::kStartCount, "START_COUNT"},
    {IntentType::kStopCount, "STOP_COUNT"},
    {IntentType::kExplore, "EXPLORE"},
    {IntentType::kMove, "MOVE"},
    {IntentType::kStop, "STOP"},
    {IntentType::kStatus, "STATUS"},
    {IntentType::kCancel, "CANCEL"},
}};

}  // namespace

std::string IntentTypeName(IntentType type) {
  for (const auto& [t, name] : kIntentNames) {
    if (t == type) return std::string(name);
  }
  return "NONE";
}

absl::StatusOr<IntentType> ParseIntentType(absl::string_view name) {
  const std::string upper = absl::AsciiStrToUpper(absl::StripAsciiWhitespace(name));
  for (const auto& [t, n] : kIntentNames) {
    if (upper == n) return t;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown intent '", name, "': expected NONE, START_COUNT, STOP_COUNT, EXPLORE, MOVE, STOP, STATUS or CANCEL"));
}

std::string FormatSlots(const Slots& slots) {
  return absl::StrJoin(slots, ";", absl::PairFormatter("="));
}

absl::StatusOr<Slots> ParseSlots(absl::string_view text) {
  Slots slots;
  text = absl::StripAsciiWhitespace(text);
  if (text.empty() || text == "-") return slots;
  for (absl::string_view pair : absl::StrSplit(text, ';', absl::SkipWhitespace())) {
    std::vector<absl::string_view> kv = absl::StrSplit(pair, absl::MaxSplits('=', 1));
    if (kv.size() != 2 || absl::StripAsciiWhitespace(kv[0]).empty()) {
      return absl::InvalidArgumentError(absl::StrCat("slot '", pair, "' is not of the form name=value"));
    }
    const std::string name(absl::StripAsciiWhitespace(kv[0]));
    if (!slots.emplace(name, std::string(absl::StripAsciiWhitespace(kv[1]))).second) {
      return absl::InvalidArgumentError(absl::StrCat("slot '", name, "' is given twice in '", text, "'"));
    }
  }
  return slots;
}

}  // namespace rackscan::speech
