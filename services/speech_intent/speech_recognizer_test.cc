// Recognition for real: a small espeak-ng test set is generated with testdata/make_testset.sh into a temporary
// folder (once for the whole suite) and decoded with PocketSphinx.

#include "services/speech_intent/speech_recognizer.h"

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/speech_intent/audio.h"
#include "services/speech_intent/command_listener.h"
#include "services/speech_intent/intent_grammar.h"
#include "services/speech_intent/manifest_evaluation.h"

namespace rackscan::speech {
namespace {

using ::testing::HasSubstr;

std::string SourceDir() {
  const char* dir = std::getenv("RACKSCAN_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

class SpeechRecognizerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    char tmpl[] = "/tmp/rackscan_speech_test_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = new std::string(tmpl);
    const std::string script = SourceDir() + "/services/speech_intent/testdata/make_testset.sh";
    const std::string cmd = "bash '" + script + "' --split small '" + *dir_ + "' 2>/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string wake_dir = *dir_ + "/wake";
    const std::string wake_cmd = "bash '" + script + "' --split small --wake 'hey forklift' '" + wake_dir + "' 2>/dev/null";
    ASSERT_EQ(std::system(wake_cmd.c_str()), 0) << wake_cmd;
    absl::StatusOr<std::unique_ptr<IntentGrammar>> g = IntentGrammar::Create(DefaultIntentDefinitions());
    ASSERT_TRUE(g.ok()) << g.status();
    grammar_ = new std::shared_ptr<const IntentGrammar>(std::move(*g));
  }
  static void TearDownTestSuite() {
    if (dir_ != nullptr) std::filesystem::remove_all(*dir_);
    delete dir_;
    delete grammar_;
    dir_ = nullptr;
    grammar_ = nullptr;
  }
  static std::unique_ptr<SpeechRecognizer> MakeRecognizer(RejectionMethod rejection, const std::string& wake = "") {
    RecognizerOptions o;
    o.rejection = rejection;
    o.wake_phrase = wake;
    return MakeRecognizer(o);
  }
  static std::unique_ptr<SpeechRecognizer> MakeRecognizer(const RecognizerOptions& o) {
    absl::StatusOr<std::unique_ptr<SpeechRecognizer>> r = CreatePocketSphinxRecognizer(o, *grammar_);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? std::move(*r) : nullptr;
  }
  static std::vector<ManifestEntry> Entries(const std::string& manifest) {
    absl::StatusOr<std::vector<ManifestEntry>> e = ReadManifest(manifest);
    EXPECT_TRUE(e.ok()) << e.status();
    return e.ok() ? *e : std::vector<ManifestEntry>{};
  }

  static std::string* dir_;
  static std::shared_ptr<const IntentGrammar>* grammar_;
};

std::string* SpeechRecognizerTest::dir_ = nullptr;
std::shared_ptr<const IntentGrammar>* SpeechRecognizerTest::grammar_ = nullptr;

TEST_F(SpeechRecognizerTest, RecognisesCommandsAndRejectsDistractors) {
  std::unique_ptr<SpeechRecognizer> recognizer = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  ASSERT_NE(recognizer, nullptr);
  const std::vector<ManifestEntry> entries = Entries(*dir_ + "/manifest.tsv");
  ASSERT_EQ(entries.size(), 22u);
  absl::StatusOr<ManifestScore> score = ScoreManifest(entries, *recognizer);
  ASSERT_TRUE(score.ok()) << score.status();
  EXPECT_EQ(score->commands, 14);
  EXPECT_EQ(score->rejections_expected, 8);
  // Measured on this set (en-gb-scotland, 160 wpm, 20 dB) with the shipped adaptation: 11 of 14 intents and
  // slots right, no distractor accepted (8 of 14 and 1 of 8 with the model as installed); the plain-grammar
  // baseline accepts 5 of 8 (see README.md, Performance).
  EXPECT_GE(score->intents_correct, 10);
  EXPECT_GE(score->slots_correct, 10);
  EXPECT_LE(score->false_accepts, 1);
}

TEST_F(SpeechRecognizerTest, PlainGrammarBaselineAcceptsMostDistractors) {
  RecognizerOptions plain;
  plain.rejection = RejectionMethod::kNone;
  plain.adapted_model_dir.clear();
  std::unique_ptr<SpeechRecognizer> baseline = MakeRecognizer(plain);
  ASSERT_NE(baseline, nullptr);
  absl::StatusOr<ManifestScore> score = ScoreManifest(Entries(*dir_ + "/manifest.tsv"), *baseline);
  ASSERT_TRUE(score.ok()) << score.status();
  EXPECT_GE(score->false_accepts, 5);  // What the phone-loop rejection is there to fix.
}

TEST_F(SpeechRecognizerTest, TheShippedAdaptationRecognisesMoreCommandsThanTheModelAsInstalled) {
  RecognizerOptions installed;
  installed.adapted_model_dir.clear();
  std::unique_ptr<SpeechRecognizer> plain = MakeRecognizer(installed);
  std::unique_ptr<SpeechRecognizer> adapted = MakeRecognizer(RecognizerOptions());
  ASSERT_TRUE(plain != nullptr && adapted != nullptr);
  const std::vector<ManifestEntry> entries = Entries(*dir_ + "/manifest.tsv");
  absl::StatusOr<ManifestScore> before = ScoreManifest(entries, *plain);
  absl::StatusOr<ManifestScore> after = ScoreManifest(entries, *adapted);
  ASSERT_TRUE(before.ok() && after.ok());
  // The small set's voice (en-gb-scotland) is not one the adaptation was made from.
  EXPECT_GT(after->intents_correct, before->intents_correct)
      << "installed " << before->intents_correct << ", adapted " << after->intents_correct << " of 14";
  EXPECT_LE(after->false_accepts, before->false_accepts + 1);
}

TEST_F(SpeechRecognizerTest, AResultDependsOnlyOnItsOwnAudio) {
  // One recognizer decodes the small set forwards, another backwards: every utterance follows other audio in
  // the two, and each pass of an utterance follows another pass, so any state carried from one decoding to the
  // next shows as a different hypothesis or confidence.
  std::unique_ptr<SpeechRecognizer> forwards = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  std::unique_ptr<SpeechRecognizer> backwards = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  ASSERT_TRUE(forwards != nullptr && backwards != nullptr);
  const std::vector<ManifestEntry> entries = Entries(*dir_ + "/manifest.tsv");
  ASSERT_FALSE(entries.empty());
  std::vector<RecognitionResult> forward_results;
  for (const ManifestEntry& e : entries) {
    absl::StatusOr<Audio16k> audio = LoadWavFile(e.wav_path);
    ASSERT_TRUE(audio.ok()) << audio.status();
    absl::StatusOr<RecognitionResult> r = forwards->Recognize(*audio);
    ASSERT_TRUE(r.ok()) << r.status();
    forward_results.push_back(*r);
  }
  for (size_t i = entries.size(); i-- > 0;) {
    absl::StatusOr<Audio16k> audio = LoadWavFile(entries[i].wav_path);
    ASSERT_TRUE(audio.ok()) << audio.status();
    absl::StatusOr<RecognitionResult> r = backwards->Recognize(*audio);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->hypothesis, forward_results[i].hypothesis) << entries[i].wav_path;
    EXPECT_EQ(r->confidence, forward_results[i].confidence) << entries[i].wav_path;
    EXPECT_EQ(r->intent.type, forward_results[i].intent.type) << entries[i].wav_path;
  }
}

TEST_F(SpeechRecognizerTest, RecognisesStopAndLeftWithSlots) {
  std::unique_ptr<SpeechRecognizer> recognizer = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  ASSERT_NE(recognizer, nullptr);
  // Lines 1 and 9 of the small set: "stop" and "a little bit to the left".
  absl::StatusOr<Audio16k> stop = LoadWavFile(*dir_ + "/wav/u0001_snr20.wav");
  ASSERT_TRUE(stop.ok()) << stop.status();
  absl::StatusOr<RecognitionResult> r = recognizer->Recognize(*stop);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->intent.type, IntentType::kStop);
  EXPECT_EQ(r->intent.transcript, "stop");
  EXPECT_GT(r->intent.confidence, 0.0);
  ASSERT_EQ(r->words.size(), 1u);
  EXPECT_LT(r->words[0].start_s, r->words[0].end_s);
  EXPECT_LE(r->words[0].end_s, stop->DurationS() + 0.01);  // Times are from the start of this utterance.

  absl::StatusOr<Audio16k> left = LoadWavFile(*dir_ + "/wav/u0009_snr20.wav");
  ASSERT_TRUE(left.ok()) << left.status();
  r = recognizer->Recognize(*left);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->intent.type, IntentType::kMove);
  EXPECT_EQ(FormatSlots(r->intent.slots), "amount=little;direction=left");
}

TEST_F(SpeechRecognizerTest, OpenMicrophoneNeedsTheWakePhrase) {
  std::unique_ptr<SpeechRecognizer> recognizer = MakeRecognizer(RejectionMethod::kPhoneLoopRatio, "hey forklift");
  ASSERT_NE(recognizer, nullptr);
  EXPECT_THAT(recognizer->Jsgf(), HasSubstr("<wake> = hey forklift;"));
  absl::StatusOr<ManifestScore> score = ScoreManifest(Entries(*dir_ + "/wake/manifest.tsv"), *recognizer);
  ASSERT_TRUE(score.ok()) << score.status();
  // 14 commands after "hey forklift", 14 without it and 8 distractors, all of which must be rejected.
  EXPECT_EQ(score->commands, 14);
  EXPECT_EQ(score->rejections_expected, 22);
  // Measured: 11 of 14 commands right, 3 of 22 accepted. Without the wake-phrase requirement the 14 bare
  // commands alone would be accepted about as often as the prefixed ones.
  EXPECT_GE(score->intents_correct, 9);
  EXPECT_LE(score->false_accepts, 4);
}

TEST_F(SpeechRecognizerTest, ListenerEndpointsAStreamOfTwoCommands) {
  std::unique_ptr<SpeechRecognizer> recognizer = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  ASSERT_NE(recognizer, nullptr);
  absl::StatusOr<Audio16k> stop = LoadWavFile(*dir_ + "/wav/u0001_snr20.wav");
  absl::StatusOr<Audio16k> explore = LoadWavFile(*dir_ + "/wav/u0006_snr20.wav");
  ASSERT_TRUE(stop.ok() && explore.ok());
  std::vector<int16_t> stream(kRecognizerSampleRateHz / 2, 0);  // 0.5 s silence.
  stream.insert(stream.end(), explore->samples.begin(), explore->samples.end());
  stream.insert(stream.end(), kRecognizerSampleRateHz, 0);
  stream.insert(stream.end(), stop->samples.begin(), stop->samples.end());
  stream.insert(stream.end(), kRecognizerSampleRateHz, 0);

  absl::StatusOr<std::unique_ptr<CommandListener>> listener = CommandListener::Create({}, std::move(recognizer));
  ASSERT_TRUE(listener.ok()) << listener.status();
  std::vector<IntentType> heard;
  constexpr size_t kChunkSamples = 1600;  // 100 ms.
  for (size_t i = 0; i < stream.size(); i += kChunkSamples) {
    const size_t n = std::min(kChunkSamples, stream.size() - i);
    absl::StatusOr<std::vector<StreamRecognition>> r = (*listener)->Push(absl::MakeConstSpan(stream.data() + i, n));
    ASSERT_TRUE(r.ok()) << r.status();
    for (const StreamRecognition& s : *r) heard.push_back(s.result.intent.type);
  }
  absl::StatusOr<std::optional<StreamRecognition>> last = (*listener)->Finish();
  ASSERT_TRUE(last.ok());
  if (last->has_value()) heard.push_back((*last)->result.intent.type);
  EXPECT_EQ(heard, (std::vector<IntentType>{IntentType::kExplore, IntentType::kStop}));
}

TEST_F(SpeechRecognizerTest, RejectsEmptyAudioAndMissingModel) {
  std::unique_ptr<SpeechRecognizer> recognizer = MakeRecognizer(RejectionMethod::kPhoneLoopRatio);
  ASSERT_NE(recognizer, nullptr);
  EXPECT_EQ(recognizer->Recognize(Audio16k{}).status().code(), absl::StatusCode::kInvalidArgument);
  RecognizerOptions o;
  o.model_dir = "/nonexistent/model";
  absl::StatusOr<std::unique_ptr<SpeechRecognizer>> r = CreatePocketSphinxRecognizer(o, *grammar_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);

  RecognizerOptions no_adaptation;
  no_adaptation.adapted_model_dir = "/nonexistent/adaptation";
  r = CreatePocketSphinxRecognizer(no_adaptation, *grammar_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(r.status().message(), HasSubstr("/nonexistent/adaptation/means"));

  // A damaged adaptation is refused with the file named, not handed to PocketSphinx (which crashes on a
  // truncated sendump).
  const std::string damaged = std::string(testing::TempDir()) + "/damaged_adaptation";
  std::filesystem::create_directories(damaged);
  for (const char* file : {"means", "variances", "sendump"}) {
    std::filesystem::copy_file(DefaultAdaptedModelDir() + "/" + file, damaged + "/" + file,
                               std::filesystem::copy_options::overwrite_existing);
  }
  std::filesystem::resize_file(damaged + "/sendump", 1000);
  RecognizerOptions truncated;
  truncated.adapted_model_dir = damaged;
  r = CreatePocketSphinxRecognizer(truncated, *grammar_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(r.status().message(), HasSubstr(damaged + "/sendump"));
  EXPECT_THAT(r.status().message(), HasSubstr("train_map.sh"));
  std::filesystem::copy_file(DefaultAdaptedModelDir() + "/sendump", damaged + "/sendump",
                             std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(damaged + "/means", 5000);
  r = CreatePocketSphinxRecognizer(truncated, *grammar_);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr(damaged));
  std::filesystem::remove_all(damaged);

  RecognizerOptions bad_weight;
  bad_weight.phone_loop_language_weight = 0.0;
  r = CreatePocketSphinxRecognizer(bad_weight, *grammar_);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("phone_loop_language_weight"));
}

}  // namespace
}  // namespace rackscan::speech
