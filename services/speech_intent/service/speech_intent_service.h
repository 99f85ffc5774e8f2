#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_SPEECH_INTENT_SERVICE_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_SPEECH_INTENT_SERVICE_H_

// The gRPC adapter of the speech library (rackscan.v1.SpeechIntentService): audio or text in, transcript and
// intent out, optionally dispatched (intent_dispatcher.h). absl::Status maps to grpc::Status in one place
// (common/status_conversion.h). PocketSphinx decoders are not thread-safe, so the service keeps pools of
// them (one for push-to-talk / unary calls, one with the wake phrase for open-microphone streams); a call
// borrows one for its duration and the pool grows when calls overlap.

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/status/statusor.h"
#include "common/open_streams.h"
#include "rackscan/v1/speech_intent.grpc.pb.h"
#include "rackscan/v1/speech_intent_options.pb.h"
#include "services/speech_intent/intent_grammar.h"
#include "services/speech_intent/service/intent_dispatcher.h"
#include "services/speech_intent/speech_recognizer.h"

namespace rackscan::speech {

// Fills defaults into unset fields and checks ranges; INVALID_ARGUMENT names the field.
absl::StatusOr<v1::SpeechIntentOptions> ResolveSpeechIntentOptions(v1::SpeechIntentOptions options);
// Recognizer options from resolved service options; `wake_phrase` empty for push-to-talk.
RecognizerOptions ToRecognizerOptions(const v1::SpeechIntentOptions& options, const std::string& wake_phrase);

// The library's intent as the contract's message.
v1::Intent ToProtoIntent(const Intent& intent);

// Recognizers with the same options, lent to one call at a time. Thread-safe.
// Recognizers of one kind, made as calls need them, at most `max_recognizers` at once. Of those given back, at
// most kMaxIdleRecognizers are kept for the next calls and the rest are freed, so a burst of calls does not
// hold its decoders for good. Thread-safe.
class RecognizerPool {
 public:
  static constexpr size_t kMaxIdleRecognizers = 2;

  RecognizerPool(RecognizerOptions options, std::shared_ptr<const IntentGrammar> grammar, size_t max_recognizers)
      : options_(std::move(options)), grammar_(std::move(grammar)), max_recognizers_(max_recognizers) {}
  // A recognizer that goes back to the pool when the returned pointer is destroyed. Creates one when none is
  // free (FAILED_PRECONDITION when the model cannot be loaded); RESOURCE_EXHAUSTED when max_recognizers are
  // in use.
  absl::StatusOr<std::unique_ptr<SpeechRecognizer>> Acquire();
  // Recognizers in use, and kept idle.
  size_t in_use() const;
  size_t idle() const;

 private:
  class Lease;
  void Release(std::unique_ptr<SpeechRecognizer> recognizer);

  const RecognizerOptions options_;
  const std::shared_ptr<const IntentGrammar> grammar_;
  const size_t max_recognizers_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<SpeechRecognizer>> free_;  // guarded by mutex_
  size_t in_use_ = 0;                                    // guarded by mutex_; counts those being created too
};

class SpeechIntentService final : public v1::SpeechIntentService::Service {
 public:
  // `options` must have passed ResolveSpeechIntentOptions. Loads the model once for each pool so that a
  // missing model fails here (FAILED_PRECONDITION), not on the first call.
  static absl::StatusOr<std::unique_ptr<SpeechIntentService>> Create(const v1::SpeechIntentOptions& options);

  // INVALID_ARGUMENT for no input, corrupt / empty WAV, unsupported sample formats, odd-length raw PCM or
  // over-long audio. Rejected speech is OK with intent NONE.
  grpc::Status Recognize(grpc::ServerContext* context, const v1::RecognizeRequest* request,
                         v1::RecognizeResponse* response) override;
  // The first message sets vehicle, mode (UNSPECIFIED = push-to-talk) and dispatch; every message may carry
  // raw 16 kHz s16le samples (an even number of bytes, else INVALID_ARGUMENT). One response per endpointed
  // utterance, rejected ones included; the utterance still open when the client half-closes is recognised
  // last. A stream the client cancels, or that Shutdown() cancels, dispatches nothing more: its open
  // utterance and the commands still queued are dropped. A STOP heard while a command is being sent to
  // navigation is sent again once that call returns, so the vehicle ends stopped whichever call navigation
  // applied last.
  grpc::Status StreamRecognize(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::StreamRecognizeResponse, v1::StreamRecognizeRequest>* stream) override;

  // Cancels every open stream, also one waiting for its client's next message (the client sees CANCELLED); call
  // before the server's Shutdown.
  void Shutdown();

 private:
  SpeechIntentService(const v1::SpeechIntentOptions& options, std::shared_ptr<const IntentGrammar> grammar);
  // Fills the response from a recognition result and dispatches it when asked.
  void Answer(const RecognitionResult& result, const std::string& vehicle_id, bool dispatch,
              v1::RecognizeResponse* response) const;
  void AnswerIntent(const Intent& intent, const std::string& vehicle_id, bool dispatch,
                    v1::RecognizeResponse* response) const;

  const v1::SpeechIntentOptions options_;
  const std::shared_ptr<const IntentGrammar> grammar_;
  RecognizerPool push_to_talk_pool_;
  RecognizerPool open_microphone_pool_;
  IntentDispatcher dispatcher_;
  std::atomic<bool> shutting_down_{false};
  OpenStreams open_streams_;
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_SERVICE_SPEECH_INTENT_SERVICE_H_
