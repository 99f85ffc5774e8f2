#include "services/speech_intent/endpointer.h"

#include <cmath>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace rackscan::speech {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kToneAmplitude = 3000.0;  // About -20 dBFS RMS.
constexpr double kNoiseStddev = 10.0;      // About -70 dBFS.
constexpr uint32_t kSeed = 7;

// Builds a signal of tone bursts and background noise, second by second.
class SignalBuilder {
 public:
  SignalBuilder() : rng_(kSeed), noise_(0.0, kNoiseStddev) {}
  SignalBuilder& Silence(double s) { return Add(s, 0.0); }
  SignalBuilder& Tone(double s) { return Add(s, kToneAmplitude); }
  std::vector<int16_t> Build() const { return samples_; }

 private:
  SignalBuilder& Add(double seconds, double amplitude) {
    const size_t n = static_cast<size_t>(seconds * kRecognizerSampleRateHz);
    for (size_t i = 0; i < n; ++i, ++t_) {
      const double v = amplitude * std::sin(2.0 * kPi * 300.0 * t_ / kRecognizerSampleRateHz) + noise_(rng_);
      samples_.push_back(static_cast<int16_t>(std::lround(v)));
    }
    return *this;
  }
  std::mt19937 rng_;
  std::normal_distribution<double> noise_;
  std::vector<int16_t> samples_;
  size_t t_ = 0;
};

std::vector<Utterance> RunInChunks(Endpointer& ep, const std::vector<int16_t>& signal, size_t chunk, bool flush) {
  std::vector<Utterance> out;
  for (size_t i = 0; i < signal.size(); i += chunk) {
    const size_t n = std::min(chunk, signal.size() - i);
    for (Utterance& u : ep.Push(absl::MakeConstSpan(signal.data() + i, n))) out.push_back(std::move(u));
  }
  if (flush) {
    if (std::optional<Utterance> u = ep.Flush()) out.push_back(std::move(*u));
  }
  return out;
}

TEST(EndpointerTest, DefaultOptionsAreValid) { EXPECT_TRUE(ValidateEndpointerOptions({}).ok()); }

TEST(EndpointerTest, RejectsPostRollLongerThanHangover) {
  EndpointerOptions o;
  o.post_roll_ms = o.hangover_ms + 1;
  EXPECT_EQ(ValidateEndpointerOptions(o).code(), absl::StatusCode::kInvalidArgument);
}

TEST(EndpointerTest, FindsOneToneBetweenSilencesWithPreAndPostRoll) {
  EndpointerOptions o;
  Endpointer ep(o);
  const std::vector<int16_t> signal = SignalBuilder().Silence(1.0).Tone(1.0).Silence(1.5).Build();
  const std::vector<Utterance> u = RunInChunks(ep, signal, 160, /*flush=*/false);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_NEAR(u[0].start_s, 1.0 - o.pre_roll_ms / 1000.0, 0.03);
  EXPECT_NEAR(u[0].end_s, 2.0 + o.post_roll_ms / 1000.0, 0.03);
  EXPECT_NEAR(u[0].audio.DurationS(), u[0].end_s - u[0].start_s, 1e-9);
  EXPECT_FALSE(ep.InSpeech());
}

TEST(EndpointerTest, GivesTheSameUtterancesForAnyChunkSize) {
  const std::vector<int16_t> signal = SignalBuilder().Silence(0.8).Tone(0.6).Silence(1.0).Tone(0.4).Silence(1.0).Build();
  Endpointer reference(EndpointerOptions{});
  const std::vector<Utterance> expected = RunInChunks(reference, signal, 160, false);
  ASSERT_EQ(expected.size(), 2u);
  for (size_t chunk : {1u, 37u, 1000u, 16000u}) {
    Endpointer ep(EndpointerOptions{});
    const std::vector<Utterance> got = RunInChunks(ep, signal, chunk, false);
    ASSERT_EQ(got.size(), expected.size()) << "chunk " << chunk;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].audio.samples, expected[i].audio.samples) << "chunk " << chunk;
    }
  }
}

TEST(EndpointerTest, OpenMicrophoneKeepsPausesShorterThanTheHangoverInOneUtterance) {
  EndpointerOptions o;
  o.hangover_ms = 500;
  Endpointer ep(o);
  const std::vector<int16_t> signal = SignalBuilder().Silence(1.0).Tone(0.4).Silence(0.3).Tone(0.4).Silence(1.0).Build();
  const std::vector<Utterance> u = RunInChunks(ep, signal, 320, false);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_NEAR(u[0].start_s, 0.8, 0.03);
}

TEST(EndpointerTest, OpenMicrophoneSplitsAtPausesLongerThanTheHangover) {
  Endpointer ep(EndpointerOptions{});
  const std::vector<int16_t> signal = SignalBuilder().Silence(1.0).Tone(0.4).Silence(1.0).Tone(0.4).Silence(1.0).Build();
  EXPECT_EQ(RunInChunks(ep, signal, 320, false).size(), 2u);
}

TEST(EndpointerTest, PushToTalkEndsOnlyAtRelease) {
  EndpointerOptions o;
  o.mode = CaptureMode::kPushToTalk;
  Endpointer ep(o);
  const std::vector<int16_t> signal = SignalBuilder().Silence(0.5).Tone(0.4).Silence(1.0).Tone(0.4).Silence(0.6).Build();
  std::vector<Utterance> during = RunInChunks(ep, signal, 320, /*flush=*/false);
  EXPECT_TRUE(during.empty());
  EXPECT_TRUE(ep.InSpeech());
  std::optional<Utterance> released = ep.Flush();
  ASSERT_TRUE(released.has_value());
  // The button is the endpointer: both bursts, the pause and the silence around them, to the last sample.
  EXPECT_EQ(released->start_s, 0.0);
  EXPECT_EQ(released->audio.samples, signal);
}

// A press in noise too loud for the energy test to find the words in still gives the recogniser all of it,
// and a release in the middle of a 10 ms frame keeps that frame's samples.
TEST(EndpointerTest, PushToTalkGivesEverythingPressedEvenWithoutSpeechFound) {
  EndpointerOptions o;
  o.mode = CaptureMode::kPushToTalk;
  Endpointer ep(o);
  const std::vector<int16_t> signal = SignalBuilder().Silence(0.7).Build();
  const std::vector<int16_t> pressed(signal.begin(), signal.begin() + 11205);  // 700.3 ms
  EXPECT_TRUE(RunInChunks(ep, pressed, 1600, /*flush=*/false).empty());
  std::optional<Utterance> released = ep.Flush();
  ASSERT_TRUE(released.has_value());
  EXPECT_EQ(released->audio.samples, pressed);
  EXPECT_FALSE(ep.Flush().has_value()) << "a release without a press gives nothing";
}

TEST(EndpointerTest, IgnoresSilenceAndClicksShorterThanMinUtterance) {
  Endpointer ep(EndpointerOptions{});
  const std::vector<int16_t> signal = SignalBuilder().Silence(1.0).Tone(0.08).Silence(1.0).Build();
  EXPECT_TRUE(RunInChunks(ep, signal, 160, /*flush=*/true).empty());
  Endpointer quiet(EndpointerOptions{});
  EXPECT_TRUE(RunInChunks(quiet, SignalBuilder().Silence(3.0).Build(), 160, true).empty());
}

TEST(EndpointerTest, AdaptsToSteadyNoiseAndStillFindsTheTone) {
  // Noise 20 dB below the tone but above min_speech_dbfs: only the floor tracker tells them apart.
  std::mt19937 rng(kSeed);
  std::normal_distribution<double> loud_noise(0.0, 300.0);
  std::vector<int16_t> signal = SignalBuilder().Silence(2.0).Tone(0.7).Silence(1.5).Build();
  for (int16_t& s : signal) s = static_cast<int16_t>(std::lround(s + loud_noise(rng)));
  Endpointer ep(EndpointerOptions{});
  const std::vector<Utterance> u = RunInChunks(ep, signal, 480, false);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_NEAR(u[0].start_s, 1.8, 0.05);
}

TEST(EndpointerTest, CutsOverLongUtterancesAtMaxLength) {
  EndpointerOptions o;
  o.max_utterance_ms = 1000;
  Endpointer ep(o);
  const std::vector<Utterance> u = RunInChunks(ep, SignalBuilder().Silence(0.5).Tone(2.5).Silence(1.0).Build(), 160, false);
  ASSERT_GE(u.size(), 2u);
  EXPECT_NEAR(u[0].audio.DurationS(), 1.0, 0.02);
}

}  // namespace
}  // namespace rackscan::speech
