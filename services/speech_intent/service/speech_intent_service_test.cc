// The service adapter in process (no server): options, typed text, audio errors and dispatch outcomes when
// the other services are missing or unreachable.

#include "services/speech_intent/service/speech_intent_service.h"

#include <memory>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "services/speech_intent/audio.h"
#include "services/speech_intent/intent_grammar.h"

namespace rackscan::speech {
namespace {

using ::testing::HasSubstr;

TEST(ResolveSpeechIntentOptionsTest, FillsDocumentedDefaults) {
  absl::StatusOr<v1::SpeechIntentOptions> options = ResolveSpeechIntentOptions({});
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->warehouse(), "warehouses/main");
  EXPECT_EQ(options->dispatch_deadline_s(), 2.0);
  EXPECT_EQ(options->wake_phrase(), "hey forklift");
  EXPECT_EQ(options->rejection(), "phone_loop");
  EXPECT_EQ(options->min_confidence(), 0.5);
  EXPECT_EQ(options->stop_min_confidence(), 0.3);
  EXPECT_EQ(options->adapted_model_dir(), DefaultAdaptedModelDir());
  EXPECT_EQ(options->phone_loop_language_weight(), 0.5);
  EXPECT_TRUE(options->non_rhotic_pronunciations());
  EXPECT_EQ(options->max_concurrent_recognitions(), 16u);
  EXPECT_EQ(ToRecognizerOptions(*options, "").adapted_model_dir, DefaultAdaptedModelDir());
  EXPECT_TRUE(ToRecognizerOptions(*options, "").non_rhotic_pronunciations);
}

TEST(ResolveSpeechIntentOptionsTest, NonRhoticPronunciationsCanBeTurnedOff) {
  v1::SpeechIntentOptions options;
  options.set_non_rhotic_pronunciations(false);
  absl::StatusOr<v1::SpeechIntentOptions> resolved = ResolveSpeechIntentOptions(options);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  EXPECT_FALSE(ToRecognizerOptions(*resolved, "").non_rhotic_pronunciations);
}

TEST(ResolveSpeechIntentOptionsTest, NoneTurnsTheAcousticAdaptationOff) {
  v1::SpeechIntentOptions options;
  options.set_adapted_model_dir("none");
  absl::StatusOr<v1::SpeechIntentOptions> resolved = ResolveSpeechIntentOptions(options);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  EXPECT_EQ(ToRecognizerOptions(*resolved, "").adapted_model_dir, "");
}

TEST(ResolveSpeechIntentOptionsTest, RejectsOutOfRangeValuesNamingTheField) {
  v1::SpeechIntentOptions options;
  options.set_dispatch_deadline_s(-1);
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("dispatch_deadline_s"));
  options = {};
  options.set_min_confidence(1.5);
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("min_confidence"));
  options = {};
  options.set_rejection("magic");
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("rejection"));
  options = {};
  options.set_phone_loop_language_weight(-1);
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("phone_loop_language_weight"));
  // Shorter than the 8.4 s a stream's endpointer can cut: such a stream would fail on its own utterance.
  options = {};
  options.set_max_utterance_s(5);
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("max_utterance_s must be in [8.4"));
  options.set_max_utterance_s(8.4);
  EXPECT_TRUE(ResolveSpeechIntentOptions(options).ok());
  // Until 2026-12-25 these started the service and failed at every count command or call.
  options = {};
  options.set_warehouse("main");
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("warehouse: 'main'"));
  options = {};
  options.set_navigation_address("not an address");
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("navigation_address"));
  options = {};
  options.set_inventory_mapping_address("127.0.0.1");
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("inventory_mapping_address"));
  options = {};
  options.set_max_concurrent_recognitions(1000);
  EXPECT_THAT(ResolveSpeechIntentOptions(options).status().message(), HasSubstr("max_concurrent_recognitions"));
}

// At most max_recognizers at once: one more is refused with a message that says why, and a recognizer given
// back serves the next call. Of those given back only kMaxIdleRecognizers are kept. Real PocketSphinx decoders.
TEST(RecognizerPoolTest, HoldsAtMostItsLimitAndKeepsOnlyAFewIdle) {
  absl::StatusOr<v1::SpeechIntentOptions> options = ResolveSpeechIntentOptions({});
  ASSERT_TRUE(options.ok()) << options.status();
  absl::StatusOr<std::unique_ptr<IntentGrammar>> grammar = IntentGrammar::Create(DefaultIntentDefinitions());
  ASSERT_TRUE(grammar.ok()) << grammar.status();
  constexpr size_t kLimit = RecognizerPool::kMaxIdleRecognizers + 1;
  RecognizerPool pool(ToRecognizerOptions(*options, ""), std::shared_ptr<const IntentGrammar>(std::move(*grammar)),
                      kLimit);
  std::vector<std::unique_ptr<SpeechRecognizer>> leased;
  for (size_t i = 0; i < kLimit; ++i) {
    absl::StatusOr<std::unique_ptr<SpeechRecognizer>> recognizer = pool.Acquire();
    ASSERT_TRUE(recognizer.ok()) << recognizer.status();
    leased.push_back(std::move(*recognizer));
  }
  EXPECT_EQ(pool.in_use(), kLimit);
  const absl::StatusOr<std::unique_ptr<SpeechRecognizer>> refused = pool.Acquire();
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(refused.status().message(), HasSubstr("max_concurrent_recognitions"));
  leased.pop_back();
  EXPECT_EQ(pool.idle(), 1u);
  absl::StatusOr<std::unique_ptr<SpeechRecognizer>> again = pool.Acquire();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(pool.idle(), 0u);  // the one given back
  leased.push_back(std::move(*again));
  leased.clear();
  EXPECT_EQ(pool.in_use(), 0u);
  EXPECT_EQ(pool.idle(), RecognizerPool::kMaxIdleRecognizers);
}

TEST(IntentDispatcherTest, ExplainsMissingAddressesInsteadOfFailing) {
  IntentDispatcher dispatcher(DispatcherOptions{});
  Intent stop;
  stop.type = IntentType::kStop;
  DispatchResult result = dispatcher.Dispatch(stop, "agv-1");
  EXPECT_FALSE(result.dispatched);
  EXPECT_THAT(result.outcome, HasSubstr("navigation_address"));
  Intent count;
  count.type = IntentType::kStartCount;
  result = dispatcher.Dispatch(count, "agv-1");
  EXPECT_FALSE(result.dispatched);
  EXPECT_THAT(result.outcome, HasSubstr("inventory_mapping_address"));
}

TEST(IntentDispatcherTest, ReportsAnUnreachableNavigationByAddress) {
  DispatcherOptions options;
  // Port 1 on loopback: nothing listens there, so the connection is refused at once.
  options.navigation_address = "127.0.0.1:1";
  options.deadline_s = 1.0;
  IntentDispatcher dispatcher(options);
  Intent move;
  move.type = IntentType::kMove;
  move.slots = {{"direction", "left"}, {"amount", "little"}};
  const DispatchResult result = dispatcher.Dispatch(move, "agv-1");
  EXPECT_FALSE(result.dispatched);
  EXPECT_THAT(result.outcome, HasSubstr("127.0.0.1:1"));
}

TEST(ToProtoIntentTest, CarriesSlotsIntoTheContractFields) {
  Intent intent;
  intent.type = IntentType::kMove;
  intent.confidence = 0.8;
  intent.slots = {{"direction", "backward"}, {"metres", "1.5"}};
  const v1::Intent proto = ToProtoIntent(intent);
  EXPECT_EQ(proto.kind(), v1::INTENT_KIND_MOVE);
  EXPECT_EQ(proto.direction(), v1::MOVE_DIRECTION_BACKWARD);
  EXPECT_DOUBLE_EQ(proto.metres(), 1.5);
  EXPECT_DOUBLE_EQ(proto.confidence(), 0.8);
}

class SpeechIntentServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<v1::SpeechIntentOptions> options = ResolveSpeechIntentOptions({});
    ASSERT_TRUE(options.ok());
    auto service = SpeechIntentService::Create(*options);
    ASSERT_TRUE(service.ok()) << service.status();
    service_ = std::move(*service);
  }
  std::unique_ptr<SpeechIntentService> service_;
};

TEST_F(SpeechIntentServiceTest, TypedTextGoesThroughTheIntentParser) {
  grpc::ServerContext context;
  v1::RecognizeRequest request;
  request.set_text("Move a little bit to the left");
  v1::RecognizeResponse response;
  ASSERT_TRUE(service_->Recognize(&context, &request, &response).ok());
  EXPECT_EQ(response.intent().kind(), v1::INTENT_KIND_MOVE);
  EXPECT_EQ(response.intent().direction(), v1::MOVE_DIRECTION_LEFT);
  EXPECT_EQ(response.intent().amount(), v1::MOVE_AMOUNT_LITTLE);
  EXPECT_FALSE(response.dispatched());
}

TEST_F(SpeechIntentServiceTest, CorruptEmptyAndOddAudioAreInvalidArguments) {
  grpc::ServerContext context;
  v1::RecognizeResponse response;
  v1::RecognizeRequest request;
  request.set_wav("RIFF\x10\x00\x00\x00WAVEjunkjunk");
  grpc::Status status = service_->Recognize(&context, &request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_FALSE(status.error_message().empty());
  request.set_pcm_s16le_16k("");
  EXPECT_EQ(service_->Recognize(&context, &request, &response).error_code(), grpc::INVALID_ARGUMENT);
  request.set_pcm_s16le_16k(std::string("\x01\x02\x03", 3));
  EXPECT_EQ(service_->Recognize(&context, &request, &response).error_code(), grpc::INVALID_ARGUMENT);
  request.clear_input();
  status = service_->Recognize(&context, &request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("text"));
}

TEST_F(SpeechIntentServiceTest, SilenceIsNoCommand) {
  grpc::ServerContext context;
  v1::RecognizeRequest request;
  const std::vector<int16_t> silence(kRecognizerSampleRateHz, 0);
  const std::vector<uint8_t> wav = EncodeWav16kMono(silence);
  request.set_wav(std::string(wav.begin(), wav.end()));
  request.set_dispatch(true);
  v1::RecognizeResponse response;
  ASSERT_TRUE(service_->Recognize(&context, &request, &response).ok());
  EXPECT_EQ(response.intent().kind(), v1::INTENT_KIND_NONE);
  EXPECT_FALSE(response.dispatched());
}

}  // namespace
}  // namespace rackscan::speech
