#include "services/speech_intent/audio.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::speech {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// A WAV file built byte by byte, so tests can write headers the library must reject.
struct WavSpec {
  uint16_t format_tag = 1;
  uint16_t channels = 1;
  uint32_t rate_hz = 16000;
  uint16_t bits = 16;
  int block_align = -1;  // -1: channels * bits / 8.
  bool extensible = false;
  bool with_list_chunk = false;
};

void PutU16(std::vector<uint8_t>* out, uint16_t v) {
  out->push_back(static_cast<uint8_t>(v & 0xFF));
  out->push_back(static_cast<uint8_t>(v >> 8));
}
void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  PutU16(out, static_cast<uint16_t>(v & 0xFFFF));
  PutU16(out, static_cast<uint16_t>(v >> 16));
}
void PutTag(std::vector<uint8_t>* out, const char* tag) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<uint8_t>(tag[i]));
}

std::vector<uint8_t> MakeWav(const WavSpec& spec, const std::vector<uint8_t>& data) {
  std::vector<uint8_t> body;
  PutTag(&body, "WAVE");
  if (spec.with_list_chunk) {
    PutTag(&body, "LIST");
    PutU32(&body, 3);  // Odd size: padded to 4.
    body.insert(body.end(), {'a', 'b', 'c', 0});
  }
  PutTag(&body, "fmt ");
  PutU32(&body, spec.extensible ? 40 : 16);
  PutU16(&body, spec.extensible ? 0xFFFE : spec.format_tag);
  PutU16(&body, spec.channels);
  PutU32(&body, spec.rate_hz);
  const int align = spec.block_align >= 0 ? spec.block_align : spec.channels * spec.bits / 8;
  PutU32(&body, spec.rate_hz * static_cast<uint32_t>(align));
  PutU16(&body, static_cast<uint16_t>(align));
  PutU16(&body, spec.bits);
  if (spec.extensible) {
    PutU16(&body, 22);
    PutU16(&body, spec.bits);
    PutU32(&body, 0);
    PutU16(&body, spec.format_tag);  // Sub-format GUID, first two bytes.
    for (int i = 0; i < 14; ++i) body.push_back(0);
  }
  PutTag(&body, "data");
  PutU32(&body, static_cast<uint32_t>(data.size()));
  body.insert(body.end(), data.begin(), data.end());
  std::vector<uint8_t> out;
  PutTag(&out, "RIFF");
  PutU32(&out, static_cast<uint32_t>(body.size()));
  out.insert(out.end(), body.begin(), body.end());
  return out;
}

std::vector<uint8_t> Int16Bytes(const std::vector<int16_t>& samples) {
  std::vector<uint8_t> out;
  for (int16_t s : samples) PutU16(&out, static_cast<uint16_t>(s));
  return out;
}

std::vector<int16_t> Sine(double freq_hz, int rate_hz, double seconds, double amplitude) {
  std::vector<int16_t> out(static_cast<size_t>(seconds * rate_hz));
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] = static_cast<int16_t>(std::lround(amplitude * std::sin(2.0 * kPi * freq_hz * i / rate_hz)));
  }
  return out;
}

double Rms(const std::vector<int16_t>& s, size_t skip) {
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = skip; i + skip < s.size(); ++i, ++n) sum += static_cast<double>(s[i]) * s[i];
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

TEST(ParseWavTest, Reads16kMono16BitUnchanged) {
  const std::vector<int16_t> samples = {0, 1000, -1000, 32767, -32768, 5};
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav({}, Int16Bytes(samples)));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, samples);
}

TEST(ParseWavTest, RoundTripsEncodeWav16kMono) {
  const std::vector<int16_t> samples = Sine(440.0, 16000, 0.1, 8000.0);
  absl::StatusOr<Audio16k> audio = ParseWav(EncodeWav16kMono(samples));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, samples);
}

TEST(ParseWavTest, AveragesStereoChannels) {
  WavSpec spec;
  spec.channels = 2;
  const std::vector<int16_t> interleaved = {1000, 3000, -2000, 0};
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, Int16Bytes(interleaved)));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, (std::vector<int16_t>{2000, -1000}));
}

TEST(ParseWavTest, ConvertsUnsigned8BitToSigned16Bit) {
  WavSpec spec;
  spec.bits = 8;
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, {128, 255, 0, 192}));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, (std::vector<int16_t>{0, 127 * 256, -128 * 256, 64 * 256}));
}

TEST(ParseWavTest, SkipsUnknownChunksAndAcceptsExtensiblePcm) {
  WavSpec spec;
  spec.with_list_chunk = true;
  spec.extensible = true;
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, Int16Bytes({7, -7})));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, (std::vector<int16_t>{7, -7}));
}

TEST(ParseWavTest, Resamples44100HzToSixteenKilohertzKeepingToneLevel) {
  WavSpec spec;
  spec.rate_hz = 44100;
  const std::vector<int16_t> tone = Sine(1000.0, 44100, 1.0, 10000.0);
  WavFormat format;
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, Int16Bytes(tone)), &format);
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(format.sample_rate_hz, 44100);
  EXPECT_EQ(audio->samples.size(), 16000u);
  // A 1 kHz tone is far below the cut-off: its level passes unchanged (RMS of a sine = A / sqrt 2).
  EXPECT_NEAR(Rms(audio->samples, 200), 10000.0 / std::sqrt(2.0), 100.0);
}

TEST(ParseWavTest, Resampling48kHzRemovesToneAboveTheNewNyquistFrequency) {
  WavSpec spec;
  spec.rate_hz = 48000;
  // 12 kHz would alias to 4 kHz at 16 kHz without the anti-alias filter.
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, Int16Bytes(Sine(12000.0, 48000, 0.5, 10000.0))));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_LT(Rms(audio->samples, 400), 100.0);
}

TEST(ParseWavTest, UpsamplesEightKilohertzAudio) {
  WavSpec spec;
  spec.rate_hz = 8000;
  absl::StatusOr<Audio16k> audio = ParseWav(MakeWav(spec, Int16Bytes(Sine(500.0, 8000, 0.5, 10000.0))));
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples.size(), 8000u);
  EXPECT_NEAR(Rms(audio->samples, 200), 10000.0 / std::sqrt(2.0), 150.0);
}

void ExpectInvalid(const absl::StatusOr<Audio16k>& audio, const std::string& message_part) {
  ASSERT_FALSE(audio.ok());
  EXPECT_EQ(audio.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(audio.status().message()), HasSubstr(message_part));
}

TEST(ParseWavTest, RejectsEmptyInput) { ExpectInvalid(ParseWav({}), "empty"); }

TEST(ParseWavTest, RejectsNonRiffData) {
  const std::vector<uint8_t> junk = {'I', 'D', '3', 4, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 3};
  ExpectInvalid(ParseWav(junk), "RIFF/WAVE");
}

TEST(ParseWavTest, RejectsDataChunkWithoutSamples) { ExpectInvalid(ParseWav(MakeWav({}, {})), "no samples"); }

TEST(ParseWavTest, RejectsFloatSamples) {
  WavSpec spec;
  spec.format_tag = 3;
  spec.bits = 32;
  ExpectInvalid(ParseWav(MakeWav(spec, std::vector<uint8_t>(16, 0))), "IEEE float");
}

TEST(ParseWavTest, Rejects24BitSamples) {
  WavSpec spec;
  spec.bits = 24;
  ExpectInvalid(ParseWav(MakeWav(spec, std::vector<uint8_t>(12, 0))), "24 bit");
}

TEST(ParseWavTest, RejectsMoreThanTwoChannels) {
  WavSpec spec;
  spec.channels = 6;
  ExpectInvalid(ParseWav(MakeWav(spec, std::vector<uint8_t>(24, 0))), "channel count 6");
}

TEST(ParseWavTest, RejectsMismatchedBlockAlign) {
  WavSpec spec;
  spec.block_align = 3;
  ExpectInvalid(ParseWav(MakeWav(spec, std::vector<uint8_t>(12, 0))), "block align");
}

TEST(ParseWavTest, RejectsTruncatedHeader) {
  std::vector<uint8_t> wav = MakeWav({}, Int16Bytes({1, 2, 3}));
  wav.resize(30);  // Cuts the fmt chunk in half.
  ExpectInvalid(ParseWav(wav), "fmt ");
}

TEST(ParseWavTest, RejectsFileWithoutDataChunk) {
  std::vector<uint8_t> wav = MakeWav({}, {});
  wav.resize(wav.size() - 8);  // Drops the (empty) data chunk header.
  ExpectInvalid(ParseWav(wav), "no 'data' chunk");
}

TEST(ParseWavTest, AcceptsDataSizeThatOverrunsTheFileUpToTheLastWholeFrame) {
  std::vector<uint8_t> wav = MakeWav({}, Int16Bytes({10, 20, 30}));
  wav.pop_back();  // Half of the last sample is missing.
  absl::StatusOr<Audio16k> audio = ParseWav(wav);
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, (std::vector<int16_t>{10, 20}));
}

// A data chunk of 7 bytes of 16-bit mono, wholly in the file: corrupt, not silently cut (until 2026-12-25 it
// gave 3 samples). Stereo with one odd sample pair is refused the same way.
TEST(ParseWavTest, RejectsADataChunkThatIsNotAWholeNumberOfFrames) {
  std::vector<uint8_t> seven = Int16Bytes({10, 20, 30});
  seven.push_back(0);
  ExpectInvalid(ParseWav(MakeWav({}, seven)), "not a whole number of 2-byte frames");
  WavSpec stereo;
  stereo.channels = 2;
  ExpectInvalid(ParseWav(MakeWav(stereo, Int16Bytes({1, 2, 3, 4, 5}))), "not a whole number of 4-byte frames");
}

// 12 s of 8-bit audio at 4 kHz: refused by its duration, from the header.
TEST(ParseWavTest, RejectsAudioLongerThanTheLimitByItsHeader) {
  WavSpec spec;
  spec.rate_hz = 4000;
  spec.bits = 8;
  const std::vector<uint8_t> wav = MakeWav(spec, std::vector<uint8_t>(4000 * 12, 128));
  ExpectInvalid(ParseWav(wav, nullptr, 10.0), "lasts 12 s, more than the 10 s");
  EXPECT_TRUE(ParseWav(wav, nullptr, 12.0).ok());
}

TEST(LoadWavFileTest, ReportsMissingFileAsNotFound) {
  absl::StatusOr<Audio16k> audio = LoadWavFile("/nonexistent/dir/x.wav");
  ASSERT_FALSE(audio.ok());
  EXPECT_EQ(audio.status().code(), absl::StatusCode::kNotFound);
}

TEST(ParseRawS16leTest, ReadsLittleEndianSamples) {
  absl::StatusOr<Audio16k> audio = ParseRawS16le(std::vector<uint8_t>{0x01, 0x00, 0xFF, 0xFF, 0x00, 0x80});
  ASSERT_TRUE(audio.ok()) << audio.status();
  EXPECT_EQ(audio->samples, (std::vector<int16_t>{1, -1, -32768}));
}

TEST(ParseRawS16leTest, RejectsEmptyAndOddLengthInput) {
  ExpectInvalid(ParseRawS16le({}), "empty");
  ExpectInvalid(ParseRawS16le(std::vector<uint8_t>{1, 2, 3}), "even number of bytes");
  // 3 s at 16 kHz against a 2 s limit.
  ExpectInvalid(ParseRawS16le(std::vector<uint8_t>(2 * 16000 * 3, 0), 2.0), "lasts 3 s, more than the 2 s");
}

}  // namespace
}  // namespace rackscan::speech
