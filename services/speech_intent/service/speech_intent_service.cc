#include "services/speech_intent/service/speech_intent_service.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/server_bootstrap.h"
#include "common/status_conversion.h"
#include "common/vehicle_id.h"
#include "services/inventory_mapping/store/request_syntax.h"
#include "services/speech_intent/audio.h"
#include "services/speech_intent/command_listener.h"

namespace rackscan::speech {
namespace {

// An empty vehicle_id is allowed (the answer says a movement needs one); a malformed one is refused here, not
// reported inside a dispatch outcome (found in review).
grpc::Status CheckVehicleId(const std::string& vehicle_id) {
  if (vehicle_id.empty() || IsValidVehicleId(vehicle_id)) return grpc::Status::OK;
  return grpc::Status(grpc::INVALID_ARGUMENT, InvalidVehicleIdMessage(vehicle_id));
}

constexpr char kDefaultWarehouse[] = "warehouses/main";
constexpr double kDefaultDispatchDeadlineS = 2.0;
constexpr double kMaxDispatchDeadlineS = 60.0;
constexpr uint32_t kDefaultMaxConcurrentRecognitions = 16;
constexpr uint32_t kMaxMaxConcurrentRecognitions = 256;
constexpr char kDefaultWakePhrase[] = "hey forklift";
constexpr char kRejectionPhoneLoop[] = "phone_loop";
constexpr char kRejectionNone[] = "none";
constexpr double kDefaultMaxUtteranceS = 30.0;
constexpr double kMaxMaxUtteranceS = 300.0;

absl::Span<const uint8_t> Bytes(const std::string& s) {
  return absl::Span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

IntentDispatcher MakeDispatcher(const v1::SpeechIntentOptions& options) {
  DispatcherOptions d;
  d.navigation_address = options.navigation_address();
  d.inventory_mapping_address = options.inventory_mapping_address();
  d.warehouse = options.warehouse();
  d.deadline_s = options.dispatch_deadline_s();
  return IntentDispatcher(std::move(d));
}

}  // namespace

absl::StatusOr<v1::SpeechIntentOptions> ResolveSpeechIntentOptions(v1::SpeechIntentOptions options) {
  *options.mutable_server() = WithServerDefaults(options.server());
  if (absl::Status status = ValidateServerOptions(options.server(), "server"); !status.ok()) return status;
  if (options.warehouse().empty()) options.set_warehouse(kDefaultWarehouse);
  if (options.dispatch_deadline_s() == 0) options.set_dispatch_deadline_s(kDefaultDispatchDeadlineS);
  if (options.model_dir().empty()) options.set_model_dir(kDefaultPocketSphinxModelDir);
  if (options.wake_phrase().empty()) options.set_wake_phrase(kDefaultWakePhrase);
  if (options.min_confidence() == 0) options.set_min_confidence(RecognizerOptions().min_confidence);
  if (options.stop_min_confidence() == 0) options.set_stop_min_confidence(RecognizerOptions().stop_min_confidence);
  if (options.rejection().empty()) options.set_rejection(kRejectionPhoneLoop);
  if (options.max_utterance_s() == 0) options.set_max_utterance_s(kDefaultMaxUtteranceS);
  if (options.adapted_model_dir().empty()) options.set_adapted_model_dir(DefaultAdaptedModelDir());
  if (options.phone_loop_language_weight() == 0) {
    options.set_phone_loop_language_weight(RecognizerOptions().phone_loop_language_weight);
  }
  if (!options.has_non_rhotic_pronunciations()) {
    options.set_non_rhotic_pronunciations(RecognizerOptions().non_rhotic_pronunciations);
  }
  if (options.max_concurrent_recognitions() == 0) {
    options.set_max_concurrent_recognitions(kDefaultMaxConcurrentRecognitions);
  }
  if (options.max_concurrent_recognitions() > kMaxMaxConcurrentRecognitions) {
    return absl::InvalidArgumentError(absl::StrCat("max_concurrent_recognitions must be at most ",
                                                   kMaxMaxConcurrentRecognitions, ", got ",
                                                   options.max_concurrent_recognitions()));
  }

  // Checked here, not at the first spoken command: a count command would fail on every call.
  if (absl::StatusOr<std::string> warehouse = inventory::ParseWarehouseName(options.warehouse()); !warehouse.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("warehouse: ", warehouse.status().message()));
  }
  for (const auto& [field, address] : {std::pair<const char*, const std::string&>{"navigation_address",
                                                                                    options.navigation_address()},
                                       {"inventory_mapping_address", options.inventory_mapping_address()}}) {
    if (!address.empty() && !IsHostPort(address)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": '", address, "' must be host:port or empty"));
    }
  }
  if (!(options.dispatch_deadline_s() > 0 && options.dispatch_deadline_s() <= kMaxDispatchDeadlineS)) {
    return absl::InvalidArgumentError(absl::StrCat("dispatch_deadline_s must be in (0, ", kMaxDispatchDeadlineS,
                                                   "] seconds, got ", options.dispatch_deadline_s()));
  }
  if (!(options.min_confidence() > 0 && options.min_confidence() <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat("min_confidence must be in (0, 1], got ", options.min_confidence()));
  }
  if (!(options.stop_min_confidence() > 0 && options.stop_min_confidence() <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("stop_min_confidence must be in (0, 1], got ", options.stop_min_confidence()));
  }
  if (options.rejection() != kRejectionPhoneLoop && options.rejection() != kRejectionNone) {
    return absl::InvalidArgumentError(absl::StrCat("rejection must be \"", kRejectionPhoneLoop, "\" or \"",
                                                   kRejectionNone, "\", got \"", options.rejection(), "\""));
  }
  // A stream's utterance can be as long as the endpointer's forced cut plus its pre- and post-roll; a lower
  // limit would refuse the streams' own long utterances with an error the client cannot act on.
  const EndpointerOptions endpointer;
  const double longest_stream_utterance_s =
      (endpointer.max_utterance_ms + endpointer.pre_roll_ms + endpointer.post_roll_ms) / 1000.0;
  if (!(options.max_utterance_s() >= longest_stream_utterance_s && options.max_utterance_s() <= kMaxMaxUtteranceS)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_utterance_s must be in [", longest_stream_utterance_s, ", ", kMaxMaxUtteranceS, "] seconds (the lower end is ",
        "the longest utterance the stream endpointer cuts), got ", options.max_utterance_s()));
  }
  if (IntentGrammar::NormalizeWords(options.wake_phrase()).empty()) {
    return absl::InvalidArgumentError("wake_phrase has no words");
  }
  if (absl::Status status = ValidateRecognizerOptions(ToRecognizerOptions(options, options.wake_phrase()));
      !status.ok()) {
    return status;
  }
  return options;
}

RecognizerOptions ToRecognizerOptions(const v1::SpeechIntentOptions& options, const std::string& wake_phrase) {
  RecognizerOptions r;
  r.model_dir = options.model_dir();
  r.rejection = options.rejection() == kRejectionNone ? RejectionMethod::kNone : RejectionMethod::kPhoneLoopRatio;
  r.wake_phrase = wake_phrase;
  r.min_confidence = options.min_confidence();
  r.stop_min_confidence = options.stop_min_confidence();
  r.max_utterance_s = options.max_utterance_s();
  r.adapted_model_dir = options.adapted_model_dir() == kNoAdaptedModel ? "" : options.adapted_model_dir();
  r.phone_loop_language_weight = options.phone_loop_language_weight();
  r.non_rhotic_pronunciations = options.non_rhotic_pronunciations();
  return r;
}

v1::Intent ToProtoIntent(const Intent& intent) {
  v1::Intent out;
  switch (intent.type) {
    case IntentType::kNone: out.set_kind(v1::INTENT_KIND_NONE); break;
    case IntentType::kStartCount: out.set_kind(v1::INTENT_KIND_START_COUNT); break;
    case IntentType::kStopCount: out.set_kind(v1::INTENT_KIND_STOP_COUNT); break;
    case IntentType::kExplore: out.set_kind(v1::INTENT_KIND_EXPLORE); break;
    case IntentType::kMove: out.set_kind(v1::INTENT_KIND_MOVE); break;
    case IntentType::kStop: out.set_kind(v1::INTENT_KIND_STOP); break;
    case IntentType::kStatus: out.set_kind(v1::INTENT_KIND_STATUS); break;
    case IntentType::kCancel: out.set_kind(v1::INTENT_KIND_CANCEL); break;
  }
  out.set_confidence(intent.confidence);
  for (const auto& [name, value] : intent.slots) {
    if (name == kSlotZone) {
      out.set_zone(value);
    } else if (name == kSlotDirection) {
      if (value == "forward") out.set_direction(v1::MOVE_DIRECTION_FORWARD);
      if (value == "backward") out.set_direction(v1::MOVE_DIRECTION_BACKWARD);
      if (value == "left") out.set_direction(v1::MOVE_DIRECTION_LEFT);
      if (value == "right") out.set_direction(v1::MOVE_DIRECTION_RIGHT);
    } else if (name == kSlotAmount) {
      if (value == "little") out.set_amount(v1::MOVE_AMOUNT_LITTLE);
      if (value == "normal") out.set_amount(v1::MOVE_AMOUNT_NORMAL);
      if (value == "lot") out.set_amount(v1::MOVE_AMOUNT_LOT);
    } else if (name == kSlotMetres) {
      double metres = 0.0;
      if (absl::SimpleAtod(value, &metres)) out.set_metres(metres);
    }
  }
  return out;
}

// A borrowed recognizer: forwards to the pooled one and gives it back when destroyed.
class RecognizerPool::Lease final : public SpeechRecognizer {
 public:
  Lease(RecognizerPool* pool, std::unique_ptr<SpeechRecognizer> inner) : pool_(pool), inner_(std::move(inner)) {}
  ~Lease() override { pool_->Release(std::move(inner_)); }
  absl::StatusOr<RecognitionResult> Recognize(const Audio16k& utterance) override {
    return inner_->Recognize(utterance);
  }
  const std::string& Jsgf() const override { return inner_->Jsgf(); }

 private:
  RecognizerPool* pool_;
  std::unique_ptr<SpeechRecognizer> inner_;
};

absl::StatusOr<std::unique_ptr<SpeechRecognizer>> RecognizerPool::Acquire() {
  std::unique_ptr<SpeechRecognizer> recognizer;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!free_.empty()) {
      recognizer = std::move(free_.back());
      free_.pop_back();
    } else if (in_use_ >= max_recognizers_) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "all ", max_recognizers_, " recognizers of this microphone mode are in use (max_concurrent_recognitions); "
          "try again when a call or stream has ended"));
    }
    ++in_use_;
  }
  if (recognizer == nullptr) {
    absl::StatusOr<std::unique_ptr<SpeechRecognizer>> created = CreatePocketSphinxRecognizer(options_, grammar_);
    if (!created.ok()) {
      std::lock_guard<std::mutex> lock(mutex_);
      --in_use_;
      return created.status();
    }
    recognizer = std::move(*created);
  }
  return std::unique_ptr<SpeechRecognizer>(new Lease(this, std::move(recognizer)));
}

void RecognizerPool::Release(std::unique_ptr<SpeechRecognizer> recognizer) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --in_use_;
    if (free_.size() < kMaxIdleRecognizers) {
      free_.push_back(std::move(recognizer));
      return;
    }
  }
  recognizer.reset();  // freed outside the lock
}

size_t RecognizerPool::in_use() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_use_;
}

size_t RecognizerPool::idle() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return free_.size();
}

SpeechIntentService::SpeechIntentService(const v1::SpeechIntentOptions& options,
                                         std::shared_ptr<const IntentGrammar> grammar)
    : options_(options),
      grammar_(grammar),
      push_to_talk_pool_(ToRecognizerOptions(options, ""), grammar, options.max_concurrent_recognitions()),
      open_microphone_pool_(ToRecognizerOptions(options, options.wake_phrase()), grammar,
                            options.max_concurrent_recognitions()),
      dispatcher_(MakeDispatcher(options)) {}

absl::StatusOr<std::unique_ptr<SpeechIntentService>> SpeechIntentService::Create(
    const v1::SpeechIntentOptions& options) {
  absl::StatusOr<std::unique_ptr<IntentGrammar>> grammar = IntentGrammar::Create(DefaultIntentDefinitions());
  if (!grammar.ok()) return grammar.status();
  std::unique_ptr<SpeechIntentService> service(
      new SpeechIntentService(options, std::shared_ptr<const IntentGrammar>(std::move(*grammar))));
  // Load one decoder of each kind now: a missing model or dictionary word fails at start-up.
  for (RecognizerPool* pool : {&service->push_to_talk_pool_, &service->open_microphone_pool_}) {
    absl::StatusOr<std::unique_ptr<SpeechRecognizer>> recognizer = pool->Acquire();
    if (!recognizer.ok()) return recognizer.status();
  }
  if (options.navigation_address().empty()) spdlog::warn("no navigation_address: navigation intents are not dispatched");
  if (options.inventory_mapping_address().empty()) {
    spdlog::warn("no inventory_mapping_address: count intents are not dispatched");
  }
  return service;
}

void SpeechIntentService::AnswerIntent(const Intent& intent, const std::string& vehicle_id, bool dispatch,
                                       v1::RecognizeResponse* response) const {
  response->set_transcript(intent.transcript);
  *response->mutable_intent() = ToProtoIntent(intent);
  if (intent.type == IntentType::kNone) {
    response->set_outcome("not a command, nothing dispatched");
    return;
  }
  if (!dispatch) {
    response->set_outcome(absl::StrCat(IntentTypeName(intent.type), " understood; dispatch not requested"));
    return;
  }
  const DispatchResult result = dispatcher_.Dispatch(intent, vehicle_id);
  response->set_dispatched(result.dispatched);
  response->set_outcome(result.outcome);
  spdlog::info("{} for '{}' -> {} ({})", IntentTypeName(intent.type), vehicle_id,
               result.dispatched ? "dispatched" : "not dispatched", result.outcome);
}

void SpeechIntentService::Answer(const RecognitionResult& result, const std::string& vehicle_id, bool dispatch,
                                 v1::RecognizeResponse* response) const {
  if (result.intent.type == IntentType::kNone) {
    response->set_transcript(result.hypothesis);
    *response->mutable_intent() = ToProtoIntent(result.intent);
    response->mutable_intent()->set_confidence(result.confidence);
    response->set_outcome(result.rejected
                              ? absl::StrCat("not understood (", result.rejection_reason, "), nothing dispatched")
                              : std::string("no command heard, nothing dispatched"));
    return;
  }
  AnswerIntent(result.intent, vehicle_id, dispatch, response);
}

grpc::Status SpeechIntentService::Recognize(grpc::ServerContext* /*context*/, const v1::RecognizeRequest* request,
                                            v1::RecognizeResponse* response) {
  if (grpc::Status vehicle = CheckVehicleId(request->vehicle_id()); !vehicle.ok()) return vehicle;
  if (request->input_case() == v1::RecognizeRequest::kText) {
    AnswerIntent(grammar_->ParseText(request->text()), request->vehicle_id(), request->dispatch(), response);
    return grpc::Status::OK;
  }
  absl::StatusOr<Audio16k> audio;
  switch (request->input_case()) {
    case v1::RecognizeRequest::kWav:
      audio = ParseWav(Bytes(request->wav()), nullptr, options_.max_utterance_s());
      break;
    case v1::RecognizeRequest::kPcmS16Le16K:
      audio = ParseRawS16le(Bytes(request->pcm_s16le_16k()), options_.max_utterance_s());
      break;
    default:
      return ToGrpcStatus(absl::InvalidArgumentError("RecognizeRequest: set one of wav, pcm_s16le_16k or text"));
  }
  if (!audio.ok()) return ToGrpcStatus(audio.status());
  absl::StatusOr<std::unique_ptr<SpeechRecognizer>> recognizer = push_to_talk_pool_.Acquire();
  if (!recognizer.ok()) return ToGrpcStatus(recognizer.status());
  absl::StatusOr<RecognitionResult> result = (*recognizer)->Recognize(*audio);
  if (!result.ok()) return ToGrpcStatus(result.status());
  Answer(*result, request->vehicle_id(), request->dispatch(), response);
  return grpc::Status::OK;
}

void SpeechIntentService::Shutdown() {
  shutting_down_ = true;
  open_streams_.CancelAll();
}

grpc::Status SpeechIntentService::StreamRecognize(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::StreamRecognizeResponse, v1::StreamRecognizeRequest>* stream) {
  const OpenStreams::Registration registration(&open_streams_, context);
  if (!registration.accepted()) return grpc::Status(grpc::UNAVAILABLE, "speech service is shutting down");
  v1::StreamRecognizeRequest request;
  if (!stream->Read(&request)) return grpc::Status::OK;  // The client closed without a first message.
  if (grpc::Status vehicle = CheckVehicleId(request.vehicle_id()); !vehicle.ok()) return vehicle;
  if (!v1::MicrophoneMode_IsValid(request.mode())) {
    return grpc::Status(grpc::INVALID_ARGUMENT,
                        absl::StrCat("mode ", static_cast<int>(request.mode()),
                                     " is no MicrophoneMode: PUSH_TO_TALK (1, also for 0) or OPEN (2)"));
  }
  const std::string vehicle_id = request.vehicle_id();
  const bool dispatch = request.dispatch();
  EndpointerOptions endpointer;
  endpointer.mode = request.mode() == v1::MICROPHONE_MODE_OPEN ? CaptureMode::kOpenMicrophone
                                                               : CaptureMode::kPushToTalk;
  RecognizerPool& pool =
      endpointer.mode == CaptureMode::kOpenMicrophone ? open_microphone_pool_ : push_to_talk_pool_;
  absl::StatusOr<std::unique_ptr<SpeechRecognizer>> recognizer = pool.Acquire();
  if (!recognizer.ok()) return ToGrpcStatus(recognizer.status());
  absl::StatusOr<std::unique_ptr<CommandListener>> listener =
      CommandListener::Create(endpointer, std::move(*recognizer));
  if (!listener.ok()) return ToGrpcStatus(listener.status());
  // The stream is taken from here on: a client can wait for the initial metadata to know its audio is heard.
  stream->SendInitialMetadata();

  // Answers go out from a dispatch thread, so that a slow call (a Move waiting out its deadline) does not stop
  // the stream's audio from being recognised. A STOP does not queue behind it: it is dispatched from the
  // reading thread at once, and the commands still queued are cancelled, so none of them moves the vehicle
  // after the stop. Writes are serialised by write_mutex.
  std::mutex write_mutex;
  std::atomic<bool> client_gone{false};
  const auto write = [&](const v1::StreamRecognizeResponse& response) {
    std::lock_guard<std::mutex> lock(write_mutex);
    if (!stream->Write(response)) client_gone = true;
  };
  std::mutex queue_mutex;
  std::condition_variable queue_changed;
  std::deque<StreamRecognition> queue;  // guarded by queue_mutex
  bool no_more = false;                 // guarded by queue_mutex
  bool abandoned = false;               // guarded by queue_mutex: drop what is queued, dispatch nothing more
  bool command_in_flight = false;       // guarded by queue_mutex: the answering thread is dispatching one
  std::optional<Intent> stop_in_flight;  // guarded by queue_mutex: a STOP sent while it was
  std::thread answering([&] {
    while (true) {
      StreamRecognition next;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_changed.wait(lock, [&] { return no_more || abandoned || !queue.empty(); });
        if (abandoned || queue.empty()) return;
        next = std::move(queue.front());
        queue.pop_front();
        command_in_flight = dispatch && next.result.intent.type != IntentType::kNone;
      }
      v1::StreamRecognizeResponse response;
      Answer(next.result, vehicle_id, dispatch, response.mutable_result());
      std::optional<Intent> stop_again;
      {
        std::lock_guard<std::mutex> lock(queue_mutex);
        command_in_flight = false;
        stop_again.swap(stop_in_flight);
      }
      if (stop_again.has_value()) {
        // Navigation may have applied this command after the STOP; the STOP must be the last word.
        const DispatchResult stopped = dispatcher_.Dispatch(*stop_again, vehicle_id);
        response.mutable_result()->set_outcome(
            absl::StrCat(response.result().outcome(), "; then stopped again (a STOP was heard while it was sent): ",
                         stopped.outcome));
        spdlog::info("STOP for '{}' sent again after a command in flight -> {}", vehicle_id, stopped.outcome);
      }
      write(response);
    }
  });
  const auto send = [&](const StreamRecognition& recognition) {
    if (!(dispatch && recognition.result.intent.type == IntentType::kStop)) {
      std::lock_guard<std::mutex> lock(queue_mutex);
      queue.push_back(recognition);
      queue_changed.notify_all();
      return !client_gone;
    }
    std::deque<StreamRecognition> cancelled;
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      cancelled.swap(queue);
      if (command_in_flight) stop_in_flight = recognition.result.intent;
    }
    v1::StreamRecognizeResponse stop;
    Answer(recognition.result, vehicle_id, dispatch, stop.mutable_result());
    write(stop);
    for (const StreamRecognition& command : cancelled) {
      v1::StreamRecognizeResponse response;
      Answer(command.result, vehicle_id, /*dispatch=*/false, response.mutable_result());
      if (command.result.intent.type != IntentType::kNone) {
        response.mutable_result()->set_outcome(absl::StrCat(IntentTypeName(command.result.intent.type),
                                                            " not dispatched: a STOP heard after it came first"));
      }
      write(response);
    }
    return !client_gone;
  };
  const auto finish_answering = [&] {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      no_more = true;
    }
    queue_changed.notify_all();
    answering.join();
  };
  const auto fail = [&](const absl::Status& status) {
    finish_answering();
    return ToGrpcStatus(status);
  };
  // The client cancelled or the service is shutting down: whatever is not dispatched yet never is.
  const auto abandon = [&] {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      abandoned = true;
    }
    queue_changed.notify_all();
    answering.join();
    if (shutting_down_) return grpc::Status(grpc::UNAVAILABLE, "speech service is shutting down");
    return grpc::Status(grpc::CANCELLED, "the client cancelled the stream; nothing more was dispatched");
  };
  int64_t message_index = 0;
  do {
    if (shutting_down_ || context->IsCancelled()) return abandon();
    if (!request.pcm_s16le_16k().empty()) {
      if (request.pcm_s16le_16k().size() % 2 != 0) {
        return fail(absl::InvalidArgumentError(
            absl::StrCat("StreamRecognize message ", message_index, ": pcm_s16le_16k has an odd number of bytes (",
                         request.pcm_s16le_16k().size(), "); send whole 16-bit samples")));
      }
      absl::StatusOr<Audio16k> chunk = ParseRawS16le(Bytes(request.pcm_s16le_16k()));
      if (!chunk.ok()) return fail(chunk.status());
      absl::StatusOr<std::vector<StreamRecognition>> results = (*listener)->Push(chunk->samples);
      if (!results.ok()) return fail(results.status());
      for (const StreamRecognition& r : *results) {
        if (!send(r)) return abandon();  // The client went away.
      }
    }
    ++message_index;
  } while (stream->Read(&request));
  // Read() also ends on a cancellation, not only on the client's half-close.
  if (shutting_down_ || context->IsCancelled()) return abandon();
  absl::StatusOr<std::optional<StreamRecognition>> last = (*listener)->Finish();
  if (!last.ok()) return fail(last.status());
  if (last->has_value()) send(**last);
  finish_answering();
  return grpc::Status::OK;
}

}  // namespace rackscan::speech
