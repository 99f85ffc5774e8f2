// rackscan-speech-intent as a real binary on loopback, dispatching to a real rackscan-inventory-mapping:
// typed and spoken commands (espeak-ng), a count session opened, queried and ended by voice commands,
// navigation dispatch to an address where nothing listens, corrupt audio, and a push-to-talk stream.

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <gtest/gtest.h>

#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "rackscan/v1/speech_intent.grpc.pb.h"
#include "services/speech_intent/audio.h"
#include "tests/integration/test_process.h"

namespace rackscan::testing {
namespace {

using ::testing::ContainsRegex;
using ::testing::HasSubstr;

auto In(int seconds) { return std::chrono::system_clock::now() + std::chrono::seconds(seconds); }

// Nothing listens on port 1 of loopback: connections are refused at once.
constexpr char kDeadNavigationAddress[] = "127.0.0.1:1";
constexpr int kStreamChunkSamples = 1600;  // 100 ms at 16 kHz.

class SpeechIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("speech");
    const char* data = std::getenv("RACKSCAN_SHARED_DATA_DIR");
    const std::string models = std::string(data != nullptr ? data : "../shared/data") + "/models/yolo-fastest-1.1-coco";
    const std::string inventory_config = dir_ + "/inventory.pbtxt";
    std::ofstream(inventory_config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir_
                                    << "/inventory.ports\" shutdown_grace_s: 2 }\n"
                                    << "database_path: \"" << dir_ << "/inventory.db\"\n"
                                    << "detector: \"yolo:" << models << "/yolo-fastest-1.1.cfg:" << models
                                    << "/yolo-fastest-1.1.weights\"\n";
    auto inventory = ChildProcess::Start(BinaryPath("rackscan-inventory-mapping"), {"--config", inventory_config},
                                         dir_ + "/inventory.log");
    ASSERT_TRUE(inventory.ok()) << inventory.status();
    inventory_.emplace(std::move(*inventory));
    auto inventory_ports = WaitForPortsFile(dir_ + "/inventory.ports", std::chrono::seconds(60));
    ASSERT_TRUE(inventory_ports.ok()) << inventory_ports.status();
    inventory_stub_ = v1::InventoryMappingService::NewStub(
        grpc::CreateChannel(inventory_ports->grpc_address, grpc::InsecureChannelCredentials()));

    const std::string speech_config = dir_ + "/speech.pbtxt";
    std::ofstream(speech_config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir_
                                 << "/speech.ports\" shutdown_grace_s: 2 }\n"
                                 << "navigation_address: \"" << kDeadNavigationAddress << "\"\n"
                                 << "inventory_mapping_address: \"" << inventory_ports->grpc_address << "\"\n"
                                 << "warehouse: \"warehouses/test\"\n"
                                 << "dispatch_deadline_s: 2\n";
    auto speech = ChildProcess::Start(BinaryPath("rackscan-speech-intent"), {"--config", speech_config},
                                      dir_ + "/speech.log");
    ASSERT_TRUE(speech.ok()) << speech.status();
    speech_.emplace(std::move(*speech));
    auto speech_ports = WaitForPortsFile(dir_ + "/speech.ports", std::chrono::seconds(60));
    ASSERT_TRUE(speech_ports.ok()) << speech_ports.status();
    speech_address_ = speech_ports->grpc_address;
    stub_ = v1::SpeechIntentService::NewStub(
        grpc::CreateChannel(speech_ports->grpc_address, grpc::InsecureChannelCredentials()));
  }

  // espeak-ng's rendering of `words` as WAV bytes (22.05 kHz mono; the service resamples it).
  std::string Speak(const std::string& words) {
    const std::string path = dir_ + "/spoken.wav";
    std::string output;
    EXPECT_EQ(RunCommand("/usr/bin/espeak-ng", {"-w", path, words}, &output), 0) << output;
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  grpc::Status Recognize(const v1::RecognizeRequest& request, v1::RecognizeResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(In(30));
    return stub_->Recognize(&context, request, response);
  }

  v1::RecognizeResponse Text(const std::string& text) {
    v1::RecognizeRequest request;
    request.set_vehicle_id("agv-1");
    request.set_text(text);
    request.set_dispatch(true);
    v1::RecognizeResponse response;
    const grpc::Status status = Recognize(request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return response;
  }

  std::vector<v1::Session> Sessions() {
    grpc::ClientContext context;
    context.set_deadline(In(10));
    v1::ListSessionsRequest request;
    request.set_parent("warehouses/test");
    v1::ListSessionsResponse response;
    EXPECT_TRUE(inventory_stub_->ListSessions(&context, request, &response).ok());
    return {response.sessions().begin(), response.sessions().end()};
  }

  std::string dir_;
  std::string speech_address_;
  std::optional<ChildProcess> inventory_;
  std::optional<ChildProcess> speech_;
  std::unique_ptr<v1::InventoryMappingService::Stub> inventory_stub_;
  std::unique_ptr<v1::SpeechIntentService::Stub> stub_;
};

TEST_F(SpeechIntegrationTest, CountSessionIsOpenedQueriedAndEndedByTypedCommands) {
  const v1::RecognizeResponse start = Text("start counting");
  EXPECT_EQ(start.intent().kind(), v1::INTENT_KIND_START_COUNT);
  EXPECT_TRUE(start.dispatched()) << start.outcome();
  EXPECT_THAT(start.outcome(), HasSubstr("warehouses/test/sessions/"));
  std::vector<v1::Session> sessions = Sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].state(), v1::SESSION_STATE_OPEN);
  EXPECT_THAT(sessions[0].vehicle_ids(), ::testing::ElementsAre("agv-1"));

  const v1::RecognizeResponse status = Text("how many boxes");
  EXPECT_EQ(status.intent().kind(), v1::INTENT_KIND_STATUS);
  EXPECT_TRUE(status.dispatched()) << status.outcome();
  EXPECT_THAT(status.outcome(), ContainsRegex("[0-9]+ boxes counted"));

  const v1::RecognizeResponse stop = Text("stop counting");
  EXPECT_EQ(stop.intent().kind(), v1::INTENT_KIND_STOP_COUNT);
  EXPECT_TRUE(stop.dispatched()) << stop.outcome();
  sessions = Sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].state(), v1::SESSION_STATE_ENDED);

  // With no open session left, STATUS says so instead of inventing a count.
  const v1::RecognizeResponse again = Text("how many boxes");
  EXPECT_FALSE(again.dispatched());
  EXPECT_THAT(again.outcome(), HasSubstr("no open count session"));
}

TEST_F(SpeechIntegrationTest, SpokenStopIsRecognisedAndUnreachableNavigationIsExplained) {
  v1::RecognizeRequest request;
  request.set_vehicle_id("agv-1");
  request.set_wav(Speak("stop"));
  request.set_dispatch(true);
  v1::RecognizeResponse response;
  const grpc::Status status = Recognize(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.intent().kind(), v1::INTENT_KIND_STOP);
  EXPECT_EQ(response.transcript(), "stop");
  EXPECT_FALSE(response.dispatched());
  EXPECT_THAT(response.outcome(), HasSubstr(std::string("navigation at ") + kDeadNavigationAddress));
}

// The operator client says so in its exit code when a command it sent was not carried out: a STOP that
// cannot reach navigation is exit 1, not 0.
TEST_F(SpeechIntegrationTest, TheOperatorClientFailsWhenTheStopIsNotDispatched) {
  std::string output;
  EXPECT_EQ(RunCommand(BinaryPath("rackscan-operator"),
                       {"--speech", speech_address_, "--vehicle", "agv-1", "say", "--text", "stop"}, &output),
            1)
      << output;
  EXPECT_THAT(output, HasSubstr("not dispatched"));
}

TEST_F(SpeechIntegrationTest, CorruptAudioIsInvalidArgumentAndTheServiceKeepsAnswering) {
  std::string wav = Speak("stop");
  wav.replace(8, 4, "WAVX");  // No longer a RIFF/WAVE file.
  v1::RecognizeRequest request;
  request.set_wav(wav);
  v1::RecognizeResponse response;
  grpc::Status status = Recognize(request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_FALSE(status.error_message().empty());

  request.set_wav(wav.substr(0, 20));  // Truncated inside the fmt chunk.
  status = Recognize(request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);

  // Ten minutes of raw audio, far over the utterance limit: refused by its length, before it is decoded.
  v1::RecognizeRequest long_request;
  long_request.set_pcm_s16le_16k(std::string(2 * 16000 * 600, '\0'));
  status = Recognize(long_request, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("lasts 600 s"));

  // A vehicle id sensing would never admit is refused up front, not reported inside a dispatch outcome.
  v1::RecognizeRequest bad_vehicle;
  bad_vehicle.set_vehicle_id("AGV 1!");
  bad_vehicle.set_text("explore");
  bad_vehicle.set_dispatch(true);
  status = Recognize(bad_vehicle, &response);
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("'AGV 1!' must be 1..63 lowercase letters"));

  // So is a stream whose first message names no microphone mode.
  {
    grpc::ClientContext context;
    context.set_deadline(In(30));
    auto stream = stub_->StreamRecognize(&context);
    v1::StreamRecognizeRequest first;
    first.set_vehicle_id("agv-1");
    first.set_mode(static_cast<v1::MicrophoneMode>(57));
    ASSERT_TRUE(stream->Write(first));
    stream->WritesDone();
    v1::StreamRecognizeResponse ignored;
    while (stream->Read(&ignored)) {
    }
    const grpc::Status refused = stream->Finish();
    EXPECT_EQ(refused.error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_THAT(refused.error_message(), HasSubstr("mode 57"));
  }

  const v1::RecognizeResponse explore = Text("explore");
  EXPECT_EQ(explore.intent().kind(), v1::INTENT_KIND_EXPLORE);
  EXPECT_FALSE(explore.dispatched());
  EXPECT_THAT(explore.outcome(), HasSubstr("unreachable"));
}

TEST_F(SpeechIntegrationTest, PushToTalkStreamYieldsTheSpokenCommand) {
  const std::string wav = Speak("stop");
  absl::StatusOr<speech::Audio16k> audio =
      speech::ParseWav(absl::Span<const uint8_t>(reinterpret_cast<const uint8_t*>(wav.data()), wav.size()));
  ASSERT_TRUE(audio.ok()) << audio.status();
  // espeak-ng's own output, leading and trailing pauses included, as the button was held.
  const std::vector<int16_t>& samples = audio->samples;
  grpc::ClientContext context;
  context.set_deadline(In(30));
  auto stream = stub_->StreamRecognize(&context);
  bool first = true;
  for (size_t i = 0; i < samples.size(); i += kStreamChunkSamples) {
    const size_t n = std::min<size_t>(kStreamChunkSamples, samples.size() - i);
    v1::StreamRecognizeRequest request;
    if (first) {
      request.set_vehicle_id("agv-1");
      request.set_mode(v1::MICROPHONE_MODE_PUSH_TO_TALK);
      first = false;
    }
    request.set_pcm_s16le_16k(std::string(reinterpret_cast<const char*>(samples.data() + i), n * sizeof(int16_t)));
    ASSERT_TRUE(stream->Write(request));
  }
  stream->WritesDone();
  std::vector<v1::StreamRecognizeResponse> responses;
  v1::StreamRecognizeResponse response;
  while (stream->Read(&response)) responses.push_back(response);
  ASSERT_TRUE(stream->Finish().ok());
  ASSERT_EQ(responses.size(), 1u);
  EXPECT_EQ(responses[0].result().intent().kind(), v1::INTENT_KIND_STOP);
  EXPECT_EQ(responses[0].result().transcript(), "stop");
  EXPECT_THAT(responses[0].result().outcome(), HasSubstr("dispatch not requested"));
}

// A navigation stand-in on loopback whose Move answers only kMoveAfterStopMs after a Stop has come (or after
// kLongestMoveS), however long the recogniser takes to hear the stop, and whose Stop and SetMode answer at once.
// The Stop's own answer goes back long before the Move's. It logs every call as it arrives ("move", "stop",
// "mode") and a Move's end ("move done").
class SlowMoveNavigation final : public v1::NavigationService::Service {
 public:
  static constexpr int kLongestMoveS = 10;
  static constexpr int kMoveAfterStopMs = 1000;
  grpc::Status Move(grpc::ServerContext*, const v1::MoveRequest*, v1::MoveResponse*) override {
    Log("move");
    bool stopped = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      stopped = stopped_.wait_for(lock, std::chrono::seconds(kLongestMoveS), [this] { return stops_ > 0; });
    }
    if (stopped) std::this_thread::sleep_for(std::chrono::milliseconds(kMoveAfterStopMs));
    Log("move done");
    return grpc::Status::OK;
  }
  grpc::Status Stop(grpc::ServerContext*, const v1::StopRequest* request, v1::StopResponse* response) override {
    Log("stop");
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stops_;
    }
    stopped_.notify_all();
    response->add_stopped_vehicle_ids(request->vehicle_id());
    return grpc::Status::OK;
  }
  grpc::Status SetMode(grpc::ServerContext*, const v1::SetModeRequest* request, v1::SetModeResponse* response) override {
    Log("mode");
    response->set_mode(request->mode());
    return grpc::Status::OK;
  }
  std::vector<std::string> calls() {
    std::lock_guard<std::mutex> lock(mutex_);
    return calls_;
  }

 private:
  void Log(const std::string& call) {
    std::lock_guard<std::mutex> lock(mutex_);
    calls_.push_back(call);
  }
  std::mutex mutex_;
  std::condition_variable stopped_;
  int stops_ = 0;  // guarded by mutex_
  std::vector<std::string> calls_;
};

// rackscan-speech-intent dispatching to a SlowMoveNavigation on loopback.
class SpeechStreamDispatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("speech_stop");
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(&navigation_);
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    const std::string config = dir_ + "/speech.pbtxt";
    std::ofstream(config) << "server { listen_address: \"127.0.0.1:0\" ports_file: \"" << dir_
                          << "/speech.ports\" shutdown_grace_s: 60 metrics_address: \"127.0.0.1:0\" }\n"
                          << "navigation_address: \"127.0.0.1:" << port << "\"\n"
                          << "dispatch_deadline_s: 5\n";
    auto speech = ChildProcess::Start(BinaryPath("rackscan-speech-intent"), {"--config", config}, dir_ + "/speech.log");
    ASSERT_TRUE(speech.ok()) << speech.status();
    speech_.emplace(std::move(*speech));
    auto ports = WaitForPortsFile(dir_ + "/speech.ports", std::chrono::seconds(60));
    ASSERT_TRUE(ports.ok()) << ports.status();
    metrics_address_ = ports->metrics_address;
    stub_ = v1::SpeechIntentService::NewStub(grpc::CreateChannel(ports->grpc_address, grpc::InsecureChannelCredentials()));
  }

  // True once the service's metrics count a StreamRecognize call that ended with `code` (within 30 s): its
  // handler has returned, and with it every dispatch the call made.
  bool StreamRecognizeEnded(const std::string& code) {
    const size_t colon = metrics_address_.rfind(':');
    if (colon == std::string::npos) return false;
    httplib::Client client(metrics_address_.substr(0, colon), std::stoi(metrics_address_.substr(colon + 1)));
    const std::string line = "StreamRecognize\",code=\"" + code + "\"}";
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto result = client.Get("/metrics");
      if (result && result->body.find(line) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  void TearDown() override {
    if (speech_.has_value()) {
      speech_->Signal(SIGTERM);
      (void)speech_->WaitForExit(std::chrono::seconds(15));
    }
    if (server_ != nullptr) server_->Shutdown();
  }

  // espeak-ng's rendering of each of `phrases` at 16 kHz, each followed by a second of silence.
  std::vector<int16_t> Spoken(const std::vector<std::string>& phrases) {
    std::vector<int16_t> samples;
    for (const std::string& words : phrases) {
      const std::string path = dir_ + "/spoken.wav";
      std::string output;
      EXPECT_EQ(RunCommand("/usr/bin/espeak-ng", {"-w", path, words}, &output), 0) << output;
      std::ifstream in(path, std::ios::binary);
      const std::string wav((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      absl::StatusOr<speech::Audio16k> audio =
          speech::ParseWav(absl::Span<const uint8_t>(reinterpret_cast<const uint8_t*>(wav.data()), wav.size()));
      EXPECT_TRUE(audio.ok()) << audio.status();
      if (!audio.ok()) return {};
      samples.insert(samples.end(), audio->samples.begin(), audio->samples.end());
      samples.insert(samples.end(), speech::kRecognizerSampleRateHz, 0);
    }
    return samples;
  }

  // Writes `samples` in 100 ms chunks, the first chunk carrying the vehicle, `mode` and dispatch.
  static bool WriteAll(grpc::ClientReaderWriter<v1::StreamRecognizeRequest, v1::StreamRecognizeResponse>* stream,
                       const std::vector<int16_t>& samples, v1::MicrophoneMode mode) {
    for (size_t i = 0; i < samples.size(); i += kStreamChunkSamples) {
      const size_t n = std::min<size_t>(kStreamChunkSamples, samples.size() - i);
      v1::StreamRecognizeRequest request;
      if (i == 0) {
        request.set_vehicle_id("agv-1");
        request.set_mode(mode);
        request.set_dispatch(true);
      }
      request.set_pcm_s16le_16k(std::string(reinterpret_cast<const char*>(samples.data() + i), n * sizeof(int16_t)));
      if (!stream->Write(request)) return false;
    }
    return true;
  }

  std::string dir_;
  std::string metrics_address_;
  SlowMoveNavigation navigation_;
  std::unique_ptr<grpc::Server> server_;
  std::optional<ChildProcess> speech_;
  std::unique_ptr<v1::SpeechIntentService::Stub> stub_;
};

// An open-microphone stream "hey forklift, go left ... hey forklift, stop" while navigation holds the Move until
// a second after a Stop comes: the STOP is answered (dispatched) before the Move's answer comes, and sent again once the Move has
// returned, since navigation may apply the Move after the first STOP. Until 2026-12-25 the stream dispatched in
// order on its reading thread, so the STOP waited for the Move; then, for a while, the STOP was sent only once.
TEST_F(SpeechStreamDispatchTest, AStopIsDispatchedAtOnceAndAgainAfterTheCommandInFlight) {
  const std::vector<int16_t> samples = Spoken({"hey forklift, go left", "hey forklift, stop"});
  ASSERT_FALSE(samples.empty());
  grpc::ClientContext context;
  context.set_deadline(In(60));
  auto stream = stub_->StreamRecognize(&context);
  ASSERT_TRUE(WriteAll(stream.get(), samples, v1::MICROPHONE_MODE_OPEN));
  stream->WritesDone();
  std::vector<v1::IntentKind> order;
  std::string move_outcome;
  v1::StreamRecognizeResponse response;
  while (stream->Read(&response)) {
    order.push_back(response.result().intent().kind());
    if (response.result().intent().kind() == v1::INTENT_KIND_STOP) {
      EXPECT_TRUE(response.result().dispatched()) << response.result().outcome();
    }
    if (response.result().intent().kind() == v1::INTENT_KIND_MOVE) move_outcome = response.result().outcome();
  }
  ASSERT_TRUE(stream->Finish().ok());
  ASSERT_EQ(order.size(), 2u);
  EXPECT_EQ(order[0], v1::INTENT_KIND_STOP) << "the STOP waited for the Move's answer";
  EXPECT_EQ(order[1], v1::INTENT_KIND_MOVE);
  EXPECT_THAT(move_outcome, HasSubstr("stopped again"));
  EXPECT_THAT(navigation_.calls(), ::testing::ElementsAre("move", "stop", "move done", "stop"));
}

// A push-to-talk stream whose client goes away before releasing the button: the command it held is never
// dispatched. Until 2026-12-25 a cancelled stream recognised and dispatched its open utterance like a release.
TEST_F(SpeechStreamDispatchTest, ACancelledStreamDispatchesNothing) {
  const std::vector<int16_t> samples = Spoken({"go left"});
  ASSERT_FALSE(samples.empty());
  grpc::ClientContext context;
  context.set_deadline(In(60));
  auto stream = stub_->StreamRecognize(&context);
  ASSERT_TRUE(WriteAll(stream.get(), samples, v1::MICROPHONE_MODE_PUSH_TO_TALK));
  // Cancelled while the service holds the open utterance, as when a client crashes.
  stream->WaitForInitialMetadata();
  context.TryCancel();
  EXPECT_EQ(stream->Finish().error_code(), grpc::CANCELLED);
  ASSERT_TRUE(StreamRecognizeEnded("CANCELLED"));  // the handler has returned: it dispatches nothing later
  EXPECT_THAT(navigation_.calls(), ::testing::IsEmpty());
}

// SIGTERM with an open-microphone stream waiting for its client's next chunk: the service cancels the stream
// and exits, well within its 60 s grace period. Until 2026-12-25 the stream held the shutdown for the whole
// grace period and was then cut off by the server.
TEST_F(SpeechStreamDispatchTest, ShutdownEndsAStreamWaitingForAudio) {
  grpc::ClientContext context;
  context.set_deadline(In(60));
  auto stream = stub_->StreamRecognize(&context);
  ASSERT_TRUE(WriteAll(stream.get(), std::vector<int16_t>(kStreamChunkSamples, 0), v1::MICROPHONE_MODE_OPEN));
  stream->WaitForInitialMetadata();  // the handler has the stream and waits for audio
  speech_->Signal(SIGTERM);
  v1::StreamRecognizeResponse response;
  while (stream->Read(&response)) {
  }
  EXPECT_EQ(stream->Finish().error_code(), grpc::CANCELLED);
  EXPECT_EQ(speech_->WaitForExit(std::chrono::seconds(30)).value_or(-1), 0)
      << "no exit within 30 s of SIGTERM: the shutdown waited for the stream";
  speech_.reset();
}

}  // namespace
}  // namespace rackscan::testing
