#include "services/speech_intent/command_listener.h"

#include <utility>

#include "absl/status/status.h"

namespace rackscan::speech {

absl::StatusOr<std::unique_ptr<CommandListener>> CommandListener::Create(const EndpointerOptions& endpointer,
                                                                         std::unique_ptr<SpeechRecognizer> recognizer) {
  if (recognizer == nullptr) return absl::InvalidArgumentError("CommandListener: recognizer is null");
  if (absl::Status s = ValidateEndpointerOptions(endpointer); !s.ok()) return s;
  return std::unique_ptr<CommandListener>(new CommandListener(endpointer, std::move(recognizer)));
}

absl::StatusOr<StreamRecognition> CommandListener::RecognizeUtterance(const Utterance& utterance) {
  absl::StatusOr<RecognitionResult> result = recognizer_->Recognize(utterance.audio);
  if (!result.ok()) return result.status();
  return StreamRecognition{std::move(*result), utterance.start_s, utterance.end_s};
}

absl::StatusOr<std::vector<StreamRecognition>> CommandListener::Push(absl::Span<const int16_t> chunk) {
  std::vector<StreamRecognition> out;
  for (const Utterance& u : endpointer_.Push(chunk)) {
    absl::StatusOr<StreamRecognition> r = RecognizeUtterance(u);
    if (!r.ok()) return r.status();
    out.push_back(std::move(*r));
  }
  return out;
}

absl::StatusOr<std::optional<StreamRecognition>> CommandListener::Finish() {
  std::optional<Utterance> u = endpointer_.Flush();
  if (!u.has_value()) return std::optional<StreamRecognition>();
  absl::StatusOr<StreamRecognition> r = RecognizeUtterance(*u);
  if (!r.ok()) return r.status();
  return std::optional<StreamRecognition>(std::move(*r));
}

}  // namespace rackscan::speech
