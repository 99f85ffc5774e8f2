// rackscan-eval speech --manifest FILE.tsv [--json] [--wake-phrase "hey forklift"] [--min-confidence 0.5]
//     [--stop-min-confidence 0.3] [--model-dir DIR] [--adapted-model DIR|none] [--phone-loop-lw 0.5]
//     [--top-n-gaussians 2] [--no-baseline] [--scores FILE.tsv] [--stream] [--speech-margin-db 10]
//     [--onset-ms 50] [--hangover-ms 500] [--pre-roll-ms 200] [--post-roll-ms 200] [--rhotic-only]
//
// Scores the speech-command recognizer (adapted model, non-rhotic pronunciations, phone-loop rejection) and the
// plain-grammar PocketSphinx baseline (the model and dictionary as installed, no rejection) on a
// manifest written by services/speech_intent/testdata/make_testset.sh. Prints intent_accuracy,
// slot_accuracy, false_accept_rate and real_time_factor for both; with --json the last stdout line is one JSON
// object. --scores writes one line per utterance (path, expected, got, confidence, hypothesis) for tuning.
// --stream feeds each file, in 100 ms chunks, through the CommandListener that StreamRecognize runs (the
// endpointer in front of the recognizer; push-to-talk, or open microphone with --wake-phrase) instead of
// recognising the file whole; a file scores its first utterance heard as a command, else NONE. The endpointer
// flags set its options (endpointer.h; defaults the service's) for the streamed runs. --rhotic-only leaves out
// the non-rhotic pronunciations (the dictionary's own only).

#include <algorithm>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include "nlohmann/json.hpp"
#include "services/speech_intent/command_listener.h"
#include "services/speech_intent/intent_grammar.h"
#include "services/speech_intent/manifest_evaluation.h"
#include "services/speech_intent/speech_recognizer.h"
#include "tests/eval/eval_json.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::speech {
namespace {

constexpr size_t kStreamChunkSamples = 1600;  // 100 ms at 16 kHz, as a microphone client sends them.

// A recognizer lent to a CommandListener that must not own it.
class BorrowedRecognizer final : public SpeechRecognizer {
 public:
  explicit BorrowedRecognizer(SpeechRecognizer* recognizer) : recognizer_(recognizer) {}
  absl::StatusOr<RecognitionResult> Recognize(const Audio16k& utterance) override {
    return recognizer_->Recognize(utterance);
  }
  const std::string& Jsgf() const override { return recognizer_->Jsgf(); }

 private:
  SpeechRecognizer* recognizer_;
};

// Recognises a file the way the streaming RPC would: chunks through a fresh CommandListener. The result is the
// first utterance heard as a command, else the last utterance's, else "no utterance endpointed"; its times
// and the audio length are those of all utterances and of the whole file.
class StreamedRecognizer final : public SpeechRecognizer {
 public:
  StreamedRecognizer(std::unique_ptr<SpeechRecognizer> recognizer, const EndpointerOptions& endpointer)
      : recognizer_(std::move(recognizer)), endpointer_(endpointer) {}
  absl::StatusOr<RecognitionResult> Recognize(const Audio16k& file) override {
    absl::StatusOr<std::unique_ptr<CommandListener>> listener =
        CommandListener::Create(endpointer_, std::make_unique<BorrowedRecognizer>(recognizer_.get()));
    if (!listener.ok()) return listener.status();
    std::vector<RecognitionResult> heard;
    for (size_t i = 0; i < file.samples.size(); i += kStreamChunkSamples) {
      const size_t n = std::min(kStreamChunkSamples, file.samples.size() - i);
      absl::StatusOr<std::vector<StreamRecognition>> results =
          (*listener)->Push(absl::Span<const int16_t>(file.samples.data() + i, n));
      if (!results.ok()) return results.status();
      for (StreamRecognition& r : *results) heard.push_back(std::move(r.result));
    }
    absl::StatusOr<std::optional<StreamRecognition>> last = (*listener)->Finish();
    if (!last.ok()) return last.status();
    if (last->has_value()) heard.push_back(std::move((*last)->result));
    RecognitionResult chosen;
    chosen.rejection_reason = "no utterance endpointed";
    for (const RecognitionResult& r : heard) {
      if (r.intent.type != IntentType::kNone) {
        chosen = r;
        break;
      }
      chosen = r;
    }
    chosen.audio_s = file.DurationS();
    chosen.processing_s = chosen.processing_cpu_s = 0.0;
    for (const RecognitionResult& r : heard) {
      chosen.processing_s += r.processing_s;
      chosen.processing_cpu_s += r.processing_cpu_s;
    }
    return chosen;
  }
  const std::string& Jsgf() const override { return recognizer_->Jsgf(); }

 private:
  std::unique_ptr<SpeechRecognizer> recognizer_;
  EndpointerOptions endpointer_;
};

constexpr int kMaxErrorsListed = 20;

nlohmann::json ScoreJson(const ManifestScore& s) {
  return {{"utterances", s.utterances},
          {"commands", s.commands},
          {"rejections_expected", s.rejections_expected},
          {"intent_accuracy", eval::OrNull(s.IntentAccuracy())},
          {"slot_accuracy", eval::OrNull(s.SlotAccuracy())},
          {"false_accept_rate", eval::OrNull(s.FalseAcceptRate())},
          {"false_accepts", s.false_accepts},
          {"real_time_factor", s.RealTimeFactor()},
          {"cpu_real_time_factor", s.CpuRealTimeFactor()},
          {"audio_s", s.audio_s}};
}

void ListErrors(const char* label, const std::vector<ManifestOutcome>& outcomes) {
  int listed = 0;
  for (const ManifestOutcome& o : outcomes) {
    if (o.slots_correct) continue;
    if (++listed > kMaxErrorsListed) break;
    std::cerr << label << " error: " << o.entry->wav_path << " expected " << IntentTypeName(o.entry->expected) << " {"
              << FormatSlots(o.entry->expected_slots) << "} got " << IntentTypeName(o.result.intent.type) << " {"
              << FormatSlots(o.result.intent.slots) << "} hyp='" << o.result.hypothesis
              << "' conf=" << o.result.confidence << "\n";
  }
}

int RunSpeechEval(const eval::EvalArgs& args) {
  const std::string manifest_path = args.GetString("manifest", "");
  const bool json = args.GetBool("json");
  const bool no_baseline = args.GetBool("no-baseline");
  const std::string scores_path = args.GetString("scores", "");
  const bool stream = args.GetBool("stream");
  RecognizerOptions options;
  options.non_rhotic_pronunciations = !args.GetBool("rhotic-only");
  options.model_dir = args.GetString("model-dir", options.model_dir);
  options.adapted_model_dir = args.GetString("adapted-model", options.adapted_model_dir);
  if (options.adapted_model_dir == kNoAdaptedModel) options.adapted_model_dir.clear();
  absl::StatusOr<double> loop_lw = args.GetDouble("phone-loop-lw", options.phone_loop_language_weight);
  options.wake_phrase = args.GetString("wake-phrase", "");
  absl::StatusOr<double> min_conf = args.GetDouble("min-confidence", options.min_confidence);
  const std::string rejection = "phone_loop_ratio";
  const std::string measure = args.GetString("confidence", "utterance");
  if (measure == "min_word") {
    options.confidence_measure = ConfidenceMeasure::kMinWord;
  } else if (measure != "utterance") {
    std::cerr << "rackscan-eval speech: --confidence must be utterance or min_word\n";
    return 2;
  }
  absl::StatusOr<double> stop_conf = args.GetDouble("stop-min-confidence", options.stop_min_confidence);
  absl::StatusOr<int64_t> top_n = args.GetInt("top-n-gaussians", options.top_n_gaussians);
  const EndpointerOptions endpointer_defaults;
  absl::StatusOr<double> speech_margin = args.GetDouble("speech-margin-db", endpointer_defaults.speech_margin_db);
  absl::StatusOr<int64_t> onset = args.GetInt("onset-ms", endpointer_defaults.onset_ms);
  absl::StatusOr<int64_t> hangover = args.GetInt("hangover-ms", endpointer_defaults.hangover_ms);
  absl::StatusOr<int64_t> pre_roll = args.GetInt("pre-roll-ms", endpointer_defaults.pre_roll_ms);
  absl::StatusOr<int64_t> post_roll = args.GetInt("post-roll-ms", endpointer_defaults.post_roll_ms);
  for (const absl::Status& s :
       {min_conf.status(), stop_conf.status(), loop_lw.status(), top_n.status(), speech_margin.status(),
        onset.status(), hangover.status(), pre_roll.status(), post_roll.status(), args.Finish()}) {
    if (!s.ok()) {
      std::cerr << "rackscan-eval speech: " << s.message() << "\n";
      return 2;
    }
  }
  if (manifest_path.empty()) {
    std::cerr << "rackscan-eval speech: --manifest FILE.tsv is required (make one with "
                 "services/speech_intent/testdata/make_testset.sh)\n";
    return 2;
  }
  options.min_confidence = *min_conf;
  options.stop_min_confidence = *stop_conf;
  options.phone_loop_language_weight = *loop_lw;
  // Out-of-int values become 0, which the recognizer's own range check then refuses.
  const bool fits_int = *top_n >= std::numeric_limits<int>::min() && *top_n <= std::numeric_limits<int>::max();
  options.top_n_gaussians = fits_int ? static_cast<int>(*top_n) : 0;
  if (absl::Status valid = ValidateRecognizerOptions(options); !valid.ok()) {
    std::cerr << "rackscan-eval speech: " << valid.message() << "\n";
    return 2;
  }
  EndpointerOptions endpointer = endpointer_defaults;
  endpointer.mode = options.wake_phrase.empty() ? CaptureMode::kPushToTalk : CaptureMode::kOpenMicrophone;
  endpointer.speech_margin_db = *speech_margin;
  // Out-of-int values become -1, which the endpointer's own range check then refuses.
  const auto as_ms = [](int64_t ms) {
    return ms >= 0 && ms <= std::numeric_limits<int>::max() ? static_cast<int>(ms) : -1;
  };
  endpointer.onset_ms = as_ms(*onset);
  endpointer.hangover_ms = as_ms(*hangover);
  endpointer.pre_roll_ms = as_ms(*pre_roll);
  endpointer.post_roll_ms = as_ms(*post_roll);
  if (absl::Status valid = ValidateEndpointerOptions(endpointer); !valid.ok()) {
    std::cerr << "rackscan-eval speech: " << valid.message() << "\n";
    return 2;
  }

  absl::StatusOr<std::vector<ManifestEntry>> entries = ReadManifest(manifest_path);
  if (!entries.ok()) {
    std::cerr << "rackscan-eval speech: " << entries.status().message() << "\n";
    return 1;
  }
  absl::StatusOr<std::unique_ptr<IntentGrammar>> grammar = IntentGrammar::Create(DefaultIntentDefinitions());
  if (!grammar.ok()) {
    std::cerr << "rackscan-eval speech: " << grammar.status().message() << "\n";
    return 1;
  }
  std::shared_ptr<const IntentGrammar> shared_grammar = std::move(*grammar);

  auto run = [&](const RecognizerOptions& o, const char* label,
                 std::vector<ManifestOutcome>* outcomes) -> absl::StatusOr<ManifestScore> {
    absl::StatusOr<std::unique_ptr<SpeechRecognizer>> recognizer = CreatePocketSphinxRecognizer(o, shared_grammar);
    if (!recognizer.ok()) return recognizer.status();
    std::cerr << "speech eval: " << label << " on " << entries->size() << " utterances"
              << (stream ? " (streamed)" : "") << "\n";
    if (!stream) return ScoreManifest(*entries, **recognizer, outcomes);
    StreamedRecognizer streamed(std::move(*recognizer), endpointer);
    return ScoreManifest(*entries, streamed, outcomes);
  };

  std::vector<ManifestOutcome> outcomes;
  absl::StatusOr<ManifestScore> score = run(options, rejection.c_str(), &outcomes);
  if (!score.ok()) {
    std::cerr << "rackscan-eval speech: " << score.status().message() << "\n";
    return 1;
  }
  ListErrors("speech", outcomes);
  if (!scores_path.empty()) {
    std::ofstream out(scores_path);
    for (const ManifestOutcome& o : outcomes) {
      out << o.entry->wav_path << "\t" << IntentTypeName(o.entry->expected) << "\t"
          << IntentTypeName(o.result.intent.type) << "\t" << o.result.confidence << "\t" << o.result.hypothesis;
      for (const RecognizedWord& w : o.result.words) out << "\t" << w.word << ":" << w.confidence << ":" << (w.end_s - w.start_s);
      out << "\n";
    }
  }
  nlohmann::json report = ScoreJson(*score);
  report["manifest"] = manifest_path;
  report["rejection"] = rejection;
  report["confidence_measure"] = measure;
  report["min_confidence"] = options.min_confidence;
  report["stop_min_confidence"] = options.stop_min_confidence;
  report["wake_phrase"] = options.wake_phrase;
  report["adapted_model_dir"] = options.adapted_model_dir.empty() ? kNoAdaptedModel : options.adapted_model_dir;
  report["phone_loop_language_weight"] = options.phone_loop_language_weight;
  report["top_n_gaussians"] = options.top_n_gaussians;
  report["non_rhotic_pronunciations"] = options.non_rhotic_pronunciations;
  report["input"] = stream ? (options.wake_phrase.empty() ? "stream_push_to_talk" : "stream_open_microphone")
                           : "whole_file";
  if (!no_baseline) {
    RecognizerOptions baseline = options;
    baseline.rejection = RejectionMethod::kNone;
    // Plain PocketSphinx: the model and the dictionary as installed.
    baseline.adapted_model_dir.clear();
    baseline.non_rhotic_pronunciations = false;
    std::vector<ManifestOutcome> baseline_outcomes;
    absl::StatusOr<ManifestScore> b = run(baseline, "plain-grammar baseline", &baseline_outcomes);
    if (!b.ok()) {
      std::cerr << "rackscan-eval speech: baseline: " << b.status().message() << "\n";
      return 1;
    }
    report["baseline"] = ScoreJson(*b);
    report["baseline"]["rejection"] = "none";
    report["baseline"]["adapted_model_dir"] = kNoAdaptedModel;
  }
  if (json) {
    std::cout << report.dump() << std::endl;
  } else {
    std::cout << report.dump(2) << std::endl;
  }
  return 0;
}

}  // namespace
}  // namespace rackscan::speech

RACKSCAN_EVAL_SUBCOMMAND("speech", "speech-command intent accuracy, false accepts and RTF on a WAV manifest",
                         rackscan::speech::RunSpeechEval);
