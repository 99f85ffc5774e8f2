#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_MANIFEST_EVALUATION_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_MANIFEST_EVALUATION_H_

// Scoring a recognizer against a test-set manifest (testdata/make_testset.sh writes them). Used by
// `rackscan-eval speech` and by the recognition tests, so both score the same way.
//
// Manifest: one utterance per line, `wav_path<TAB>expected_intent<TAB>slots`; expected_intent NONE for speech
// that must be rejected; slots `name=value;...` (empty or "-" for none). Relative WAV paths are relative to
// the manifest's folder. Blank lines and lines starting with '#' are skipped.

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/speech_intent/intent.h"
#include "services/speech_intent/speech_recognizer.h"

namespace rackscan::speech {

struct ManifestEntry {
  std::string wav_path;  // Absolute or relative to the working folder after ReadManifest.
  IntentType expected = IntentType::kNone;
  Slots expected_slots;
};

// NOT_FOUND when the file cannot be opened; INVALID_ARGUMENT naming the line for a line without 3 tab-separated
// fields (the third may be empty), an unknown intent or bad slots, and for a manifest without entries.
absl::StatusOr<std::vector<ManifestEntry>> ReadManifest(const std::string& path);

struct ManifestScore {
  int utterances = 0;
  int commands = 0;           // Lines whose expected intent is not NONE.
  int rejections_expected = 0;  // NONE lines.
  int intents_correct = 0;    // Command lines with the right intent.
  int slots_correct = 0;      // Command lines with the right intent and exactly the expected slots.
  int false_accepts = 0;      // NONE lines that produced an intent.
  double audio_s = 0.0;
  double processing_s = 0.0;      // Wall clock.
  double processing_cpu_s = 0.0;  // CPU time of the recognising thread.
  // Share of command lines with the right intent; empty when the manifest has no command line (and the false
  // accept rate when it has no NONE line): a rate over nothing is no score.
  std::optional<double> IntentAccuracy() const { return Share(intents_correct, commands); }
  std::optional<double> SlotAccuracy() const { return Share(slots_correct, commands); }
  std::optional<double> FalseAcceptRate() const { return Share(false_accepts, rejections_expected); }
  // Wall-clock processing time over audio time.
  double RealTimeFactor() const { return audio_s > 0.0 ? processing_s / audio_s : 0.0; }
  // CPU time over audio time: the real-time factor on an otherwise idle core.
  double CpuRealTimeFactor() const { return audio_s > 0.0 ? processing_cpu_s / audio_s : 0.0; }

 private:
  static std::optional<double> Share(int part, int whole) {
    return whole > 0 ? std::optional<double>(static_cast<double>(part) / whole) : std::nullopt;
  }
};

// One line's outcome, for error listings.
struct ManifestOutcome {
  const ManifestEntry* entry = nullptr;
  RecognitionResult result;
  bool intent_correct = false;
  bool slots_correct = false;
};

// Loads every WAV (an unreadable or malformed WAV fails the whole run with its path in the message) and
// recognises it as one push-to-talk utterance. `outcomes` (optional) receives every line's outcome.
absl::StatusOr<ManifestScore> ScoreManifest(const std::vector<ManifestEntry>& entries, SpeechRecognizer& recognizer,
                                            std::vector<ManifestOutcome>* outcomes = nullptr);

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_MANIFEST_EVALUATION_H_
