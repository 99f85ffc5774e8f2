#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_COMMAND_LISTENER_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_COMMAND_LISTENER_H_

// A chunked audio stream in, recognised commands out: an Endpointer in front of a SpeechRecognizer. This is
// what the streaming RPC of the speech service wraps (one listener per stream).
//
//   push-to-talk:   Push() chunks while the button is held, Finish() at release -> at most one result.
//   open microphone: Push() chunks forever; each utterance that ends yields a result. The recognizer should
//                    then have a wake phrase (RecognizerOptions::wake_phrase), so that talk near the
//                    forklift that does not start with "hey forklift" is rejected.

#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "services/speech_intent/endpointer.h"
#include "services/speech_intent/speech_recognizer.h"

namespace rackscan::speech {

// A result with where it was in the stream.
struct StreamRecognition {
  RecognitionResult result;
  double start_s = 0.0;  // Seconds from the start of the stream.
  double end_s = 0.0;
};

// Not thread-safe: one listener per stream, fed from one thread.
class CommandListener {
 public:
  // INVALID_ARGUMENT for invalid endpointer options or a null recognizer.
  static absl::StatusOr<std::unique_ptr<CommandListener>> Create(const EndpointerOptions& endpointer,
                                                                 std::unique_ptr<SpeechRecognizer> recognizer);

  // Feeds 16 kHz mono samples; returns a result for every utterance that ended inside this chunk (also
  // rejected ones, with intent NONE, so the caller can show "not understood"). Errors from the recognizer
  // are passed on; the listener stays usable.
  absl::StatusOr<std::vector<StreamRecognition>> Push(absl::Span<const int16_t> chunk);

  // End of stream / button release: recognises the utterance still open, if any.
  absl::StatusOr<std::optional<StreamRecognition>> Finish();

 private:
  CommandListener(const EndpointerOptions& options, std::unique_ptr<SpeechRecognizer> recognizer)
      : endpointer_(options), recognizer_(std::move(recognizer)) {}
  absl::StatusOr<StreamRecognition> RecognizeUtterance(const Utterance& utterance);

  Endpointer endpointer_;
  std::unique_ptr<SpeechRecognizer> recognizer_;
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_COMMAND_LISTENER_H_
