#include "services/speech_intent/manifest_evaluation.h"

#include <fstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "services/speech_intent/audio.h"
#include "services/speech_intent/intent_grammar.h"

namespace rackscan::speech {

absl::StatusOr<std::vector<ManifestEntry>> ReadManifest(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open manifest '", path, "'"));
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  std::vector<ManifestEntry> entries;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (absl::StripAsciiWhitespace(line).empty() || line[0] == '#') continue;
    std::vector<std::string> fields = absl::StrSplit(line, '\t');
    if (fields.size() == 2) fields.emplace_back();
    if (fields.size() != 3) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": expected 3 tab-separated fields "
                                                     "(wav_path, expected_intent, slots), got ", fields.size()));
    }
    ManifestEntry e;
    e.wav_path = fields[0];
    if (e.wav_path.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": empty wav_path"));
    if (e.wav_path[0] != '/') e.wav_path = dir + e.wav_path;
    absl::StatusOr<IntentType> type = ParseIntentType(fields[1]);
    if (!type.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": ", type.status().message()));
    e.expected = *type;
    absl::StatusOr<Slots> slots = ParseSlots(fields[2]);
    if (!slots.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": ", slots.status().message()));
    e.expected_slots = std::move(*slots);
    // A line may leave a default out ("left" as MOVE direction=left, as the issue writes it); it is compared
    // with it filled in (found in review: such a line never had its slots right).
    AddDefaultSlots(DefaultIntentDefinitions(), e.expected, &e.expected_slots);
    entries.push_back(std::move(e));
  }
  if (entries.empty()) return absl::InvalidArgumentError(absl::StrCat("manifest '", path, "' has no entries"));
  return entries;
}

absl::StatusOr<ManifestScore> ScoreManifest(const std::vector<ManifestEntry>& entries, SpeechRecognizer& recognizer,
                                            std::vector<ManifestOutcome>* outcomes) {
  ManifestScore score;
  for (const ManifestEntry& e : entries) {
    absl::StatusOr<Audio16k> audio = LoadWavFile(e.wav_path);
    if (!audio.ok()) return audio.status();
    absl::StatusOr<RecognitionResult> result = recognizer.Recognize(*audio);
    if (!result.ok()) {
      return absl::Status(result.status().code(), absl::StrCat(e.wav_path, ": ", result.status().message()));
    }
    ManifestOutcome outcome;
    outcome.entry = &e;
    ++score.utterances;
    score.audio_s += result->audio_s;
    score.processing_s += result->processing_s;
    score.processing_cpu_s += result->processing_cpu_s;
    const IntentType got = result->intent.type;
    if (e.expected == IntentType::kNone) {
      ++score.rejections_expected;
      if (got != IntentType::kNone) ++score.false_accepts;
      outcome.intent_correct = outcome.slots_correct = got == IntentType::kNone;
    } else {
      ++score.commands;
      outcome.intent_correct = got == e.expected;
      outcome.slots_correct = outcome.intent_correct && result->intent.slots == e.expected_slots;
      score.intents_correct += outcome.intent_correct ? 1 : 0;
      score.slots_correct += outcome.slots_correct ? 1 : 0;
    }
    outcome.result = std::move(*result);
    if (outcomes != nullptr) outcomes->push_back(std::move(outcome));
  }
  return score;
}

}  // namespace rackscan::speech
