#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_SPEECH_RECOGNIZER_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_SPEECH_RECOGNIZER_H_

// Speech-to-intent recognition of one endpointed utterance: the interface, its options and its factory.
// The one backend is PocketSphinx (5prealpha, Debian's pocketsphinx-en-us model) with a JSGF grammar
// generated from the intent definitions (intent_grammar.h).

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/speech_intent/audio.h"
#include "services/speech_intent/intent.h"
#include "services/speech_intent/intent_grammar.h"

namespace rackscan::speech {

// Where Debian's pocketsphinx-en-us puts the model.
inline constexpr char kDefaultPocketSphinxModelDir[] = "/usr/share/pocketsphinx/model/en-us";

// The shipped MAP adaptation of the en-us model (services/speech_intent/model/espeak_map, made by
// adapt/train_map.sh from the espeak-ng voices of the `adapt` split).
std::string DefaultAdaptedModelDir();
// What configuration files and flags write for "the model as installed" (RecognizerOptions: empty).
inline constexpr char kNoAdaptedModel[] = "none";

// How out-of-grammar speech is rejected.
enum class RejectionMethod {
  // Baseline: plain PocketSphinx with the JSGF grammar; any hypothesis the grammar search returns is
  // accepted with confidence 1. Nearly every word is forced onto some command.
  kNone,
  // Two passes over the same audio: the grammar search and an unconstrained phone loop (PocketSphinx's
  // allphone search with the en-us phone language model). For every word of the grammar hypothesis the
  // acoustic log-likelihood of its frames under the grammar path is compared with the phone loop's over the
  // same frames; confidence = exp(min over words of the per-frame log-likelihood ratio), in (0, 1].
  // In-grammar speech scores close to 1, words forced onto a command score low.
  kPhoneLoopRatio,
};

// Which likelihood ratio becomes the confidence (kPhoneLoopRatio).
enum class ConfidenceMeasure {
  // Whole utterance: (grammar path score - phone loop score over all frames) / frames of command words.
  kUtterance,
  // The worst word: per-frame ratio over each word's frames, minimum over the words.
  kMinWord,
};

struct RecognizerOptions {
  // Folder with the acoustic model (`en-us/`), `cmudict-en-us.dict` and `en-us-phone.lm.bin`.
  std::string model_dir = kDefaultPocketSphinxModelDir;
  // Folder with MAP-adapted `means`, `variances` and `sendump` (mixture weights) of the en-us model
  // (adapt/train_map.sh), used in place of the model's own by both passes; empty: the model as installed.
  std::string adapted_model_dir = DefaultAdaptedModelDir();
  // Give every grammar word its non-rhotic pronunciation beside the CMU dictionary's American ones
  // (pronunciation_dictionary.h NonRhoticPronunciation): "start" said as "staht" is otherwise nearer "stop".
  bool non_rhotic_pronunciations = true;
  RejectionMethod rejection = RejectionMethod::kPhoneLoopRatio;
  ConfidenceMeasure confidence_measure = ConfidenceMeasure::kUtterance;
  // Open microphone: the words that must start every command ("hey forklift"); empty for push-to-talk.
  std::string wake_phrase;
  // Minimum confidence (0..1) to accept any intent but STOP.
  double min_confidence = 0.5;
  // Minimum confidence to accept STOP: lower, because a missed stop costs more than a needless one.
  double stop_min_confidence = 0.3;
  // Gaussians per mixture scored exactly in each frame (PocketSphinx -topn, default there 4); 2 cuts the
  // acoustic scoring time by about a fifth.
  int top_n_gaussians = 2;
  // Scale of the confidence: confidence = exp(llr / score_units_per_confidence_nat), llr being the per-frame
  // difference of PocketSphinx acoustic scores (decoder log units) between the command grammar path and the
  // phone loop. Larger values give confidences closer to 1.
  double score_units_per_confidence_nat = 10.0;
  // Language weight of the phone-loop search (the grammar search keeps PocketSphinx's 6.5). Low, so that the
  // loop's path is the acoustically best phone string rather than the one with the fewest phones: that is the
  // denominator the likelihood ratio needs. 0.5 was chosen on the tune split (services/speech_intent/README.md).
  double phone_loop_language_weight = 0.5;
  // Shortest utterance the recognizer looks at, seconds; shorter audio is NONE without decoding.
  double min_utterance_s = 0.1;
  // Longest utterance accepted, seconds; longer audio is INVALID_ARGUMENT (endpoint it first).
  double max_utterance_s = 30.0;
};

// INVALID_ARGUMENT naming the field for out-of-range options.
absl::Status ValidateRecognizerOptions(const RecognizerOptions& options);

// One word of the grammar hypothesis.
struct RecognizedWord {
  std::string word;
  double start_s = 0.0;  // From the start of the utterance, seconds.
  double end_s = 0.0;
  // exp(per-frame log-likelihood ratio of the word against the phone loop), in (0, 1]; 1 for kNone.
  double confidence = 1.0;
};

struct RecognitionResult {
  // The accepted intent (NONE when rejected or nothing was heard). Its transcript is the hypothesis without
  // the wake phrase; its confidence is the recognition confidence.
  Intent intent;
  // What the grammar search heard, wake phrase included; "" when it reached no final state.
  std::string hypothesis;
  std::vector<RecognizedWord> words;
  // Confidence of the hypothesis before the acceptance decision (1 for RejectionMethod::kNone).
  double confidence = 0.0;
  bool rejected = false;          // True when a hypothesis was heard but not accepted.
  std::string rejection_reason;   // Why, for logs and the operator's display.
  double audio_s = 0.0;           // Utterance length, seconds.
  double processing_s = 0.0;      // Wall-clock time spent recognising, seconds.
  double processing_cpu_s = 0.0;  // CPU time of the calling thread spent recognising, seconds.
};

// One utterance in, one result out. Not thread-safe: use one recognizer per thread. Decoding is
// deterministic: the same audio gives the same result.
class SpeechRecognizer {
 public:
  virtual ~SpeechRecognizer() = default;

  // Recognises a whole utterance (16 kHz mono). INVALID_ARGUMENT for empty or over-long audio; INTERNAL when
  // the decoder fails.
  virtual absl::StatusOr<RecognitionResult> Recognize(const Audio16k& utterance) = 0;

  // The JSGF grammar the recognizer decodes with.
  virtual const std::string& Jsgf() const = 0;
};

// Loads the model and builds the recognition grammar from `grammar`, which the recognizer keeps for parsing
// its hypotheses.
// FAILED_PRECONDITION when the model files are missing or a grammar word is not in the dictionary (the
// message lists them); INVALID_ARGUMENT for bad options.
absl::StatusOr<std::unique_ptr<SpeechRecognizer>> CreatePocketSphinxRecognizer(
    const RecognizerOptions& options, std::shared_ptr<const IntentGrammar> grammar);

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_SPEECH_RECOGNIZER_H_
