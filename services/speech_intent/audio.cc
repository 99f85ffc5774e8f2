#include "services/speech_intent/audio.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::speech {
namespace {

constexpr uint16_t kWavFormatPcm = 1;
constexpr uint16_t kWavFormatIeeeFloat = 3;
constexpr uint16_t kWavFormatALaw = 6;
constexpr uint16_t kWavFormatMuLaw = 7;
constexpr uint16_t kWavFormatExtensible = 0xFFFE;
constexpr size_t kRiffHeaderBytes = 12;
constexpr size_t kChunkHeaderBytes = 8;
constexpr size_t kMinFmtChunkBytes = 16;
constexpr size_t kExtensibleFmtChunkBytes = 40;
constexpr size_t kExtensibleSubFormatOffset = 24;
constexpr int kMinSampleRateHz = 4000;
constexpr int kMaxSampleRateHz = 192000;
constexpr int kMaxChannels = 2;
// Zero crossings of the windowed sinc on each side of the interpolation point.
constexpr int kResamplerHalfTaps = 16;
// Cut-off as a share of the lower Nyquist frequency; leaves a transition band so the window can roll off.
constexpr double kResamplerCutoffShare = 0.95;
constexpr double kPi = 3.14159265358979323846;
constexpr int kUint8Midpoint = 128;
constexpr float kUint8ToInt16Scale = 256.0f;

uint16_t ReadU16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t ReadU32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
         (static_cast<uint32_t>(p[3]) << 24);
}

std::string FormatTagName(uint16_t tag) {
  switch (tag) {
    case kWavFormatIeeeFloat:
      return "IEEE float";
    case kWavFormatALaw:
      return "A-law";
    case kWavFormatMuLaw:
      return "mu-law";
    default:
      return absl::StrCat("format tag ", tag);
  }
}

int16_t ClampToInt16(float v) {
  const float scaled = std::round(v);
  return static_cast<int16_t>(std::clamp(scaled, -32768.0f, 32767.0f));
}

}  // namespace

std::vector<float> ResampleWindowedSinc(const std::vector<float>& in, int in_rate_hz, int out_rate_hz) {
  if (in_rate_hz == out_rate_hz || in.empty()) return in;
  const double ratio = static_cast<double>(out_rate_hz) / in_rate_hz;
  // Cut-off in cycles per input sample x 2 (1.0 = the input Nyquist frequency).
  const double cutoff = kResamplerCutoffShare * std::min(1.0, ratio);
  const double half_width = kResamplerHalfTaps / cutoff;  // In input samples.
  const size_t n_out = static_cast<size_t>(std::llround(static_cast<double>(in.size()) * ratio));
  std::vector<float> out(n_out);
  const int64_t n_in = static_cast<int64_t>(in.size());
  for (size_t j = 0; j < n_out; ++j) {
    const double t = static_cast<double>(j) / ratio;  // Position in input samples.
    const int64_t first = static_cast<int64_t>(std::ceil(t - half_width));
    const int64_t last = static_cast<int64_t>(std::floor(t + half_width));
    double acc = 0.0;
    double weight_sum = 0.0;
    for (int64_t k = std::max<int64_t>(first, 0); k <= std::min<int64_t>(last, n_in - 1); ++k) {
      const double d = t - static_cast<double>(k);
      const double x = cutoff * d;
      const double sinc = std::abs(x) < 1e-9 ? 1.0 : std::sin(kPi * x) / (kPi * x);
      const double window = 0.5 * (1.0 + std::cos(kPi * d / half_width));
      const double w = cutoff * sinc * window;
      acc += w * in[static_cast<size_t>(k)];
      weight_sum += w;
    }
    // Normalising by the summed weights keeps DC gain at exactly 1, also near the edges of the signal.
    out[j] = weight_sum > 1e-9 ? static_cast<float>(acc / weight_sum) : 0.0f;
  }
  return out;
}

absl::StatusOr<Audio16k> ParseWav(absl::Span<const uint8_t> bytes, WavFormat* format_out, double max_duration_s) {
  if (bytes.empty()) return absl::InvalidArgumentError("WAV audio is empty (0 bytes)");
  if (bytes.size() < kRiffHeaderBytes || std::memcmp(bytes.data(), "RIFF", 4) != 0 ||
      std::memcmp(bytes.data() + 8, "WAVE", 4) != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "not a WAV file: expected a RIFF/WAVE header in the first 12 bytes (got ", bytes.size(), " bytes)"));
  }
  bool have_fmt = false;
  uint16_t format_tag = 0;
  WavFormat fmt;
  int block_align = 0;
  const uint8_t* data = nullptr;
  size_t data_bytes = 0;
  bool data_cut_by_end_of_file = false;
  size_t pos = kRiffHeaderBytes;
  while (pos + kChunkHeaderBytes <= bytes.size()) {
    const uint8_t* chunk = bytes.data() + pos;
    const uint32_t chunk_size = ReadU32(chunk + 4);
    const size_t body = pos + kChunkHeaderBytes;
    const size_t available = bytes.size() - body;
    if (std::memcmp(chunk, "fmt ", 4) == 0) {
      if (chunk_size < kMinFmtChunkBytes || available < kMinFmtChunkBytes) {
        return absl::InvalidArgumentError(
            absl::StrCat("corrupt WAV: the 'fmt ' chunk has ", std::min<size_t>(chunk_size, available),
                         " bytes, at least 16 are needed"));
      }
      const uint8_t* f = bytes.data() + body;
      format_tag = ReadU16(f);
      fmt.channels = ReadU16(f + 2);
      fmt.sample_rate_hz = static_cast<int>(ReadU32(f + 4));
      block_align = ReadU16(f + 12);
      fmt.bits_per_sample = ReadU16(f + 14);
      if (format_tag == kWavFormatExtensible) {
        if (chunk_size < kExtensibleFmtChunkBytes || available < kExtensibleFmtChunkBytes) {
          return absl::InvalidArgumentError("corrupt WAV: WAVE_FORMAT_EXTENSIBLE 'fmt ' chunk is shorter than 40 bytes");
        }
        format_tag = ReadU16(f + kExtensibleSubFormatOffset);  // First two bytes of the sub-format GUID.
      }
      have_fmt = true;
    } else if (std::memcmp(chunk, "data", 4) == 0) {
      data = bytes.data() + body;
      data_bytes = std::min<size_t>(chunk_size, available);
      data_cut_by_end_of_file = chunk_size > available;
      break;
    }
    // Chunks are padded to an even size.
    const size_t advance = kChunkHeaderBytes + static_cast<size_t>(chunk_size) + (chunk_size & 1u);
    if (advance > bytes.size() - pos) break;
    pos += advance;
  }
  if (!have_fmt) return absl::InvalidArgumentError("corrupt WAV: no 'fmt ' chunk before the audio data");
  if (data == nullptr) return absl::InvalidArgumentError("corrupt WAV: no 'data' chunk");
  if (format_out != nullptr) *format_out = fmt;
  if (format_tag != kWavFormatPcm) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported WAV sample format ", FormatTagName(format_tag),
                                                   ": only integer PCM (8 or 16 bit) is accepted"));
  }
  if (fmt.bits_per_sample != 8 && fmt.bits_per_sample != 16) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported WAV sample width ", fmt.bits_per_sample,
                                                   " bit: only 8-bit and 16-bit PCM are accepted"));
  }
  if (fmt.channels < 1 || fmt.channels > kMaxChannels) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported WAV channel count ", fmt.channels, ": only mono and stereo are accepted"));
  }
  if (fmt.sample_rate_hz < kMinSampleRateHz || fmt.sample_rate_hz > kMaxSampleRateHz) {
    return absl::InvalidArgumentError(absl::StrCat("unsupported WAV sample rate ", fmt.sample_rate_hz,
                                                   " Hz: must be within ", kMinSampleRateHz, "..",
                                                   kMaxSampleRateHz, " Hz"));
  }
  const int bytes_per_sample = fmt.bits_per_sample / 8;
  const int frame_bytes = bytes_per_sample * fmt.channels;
  if (block_align != frame_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("corrupt WAV: block align ", block_align, " does not match ",
                                                   fmt.channels, " channel(s) x ", fmt.bits_per_sample,
                                                   " bit = ", frame_bytes, " bytes"));
  }
  // A size left unset by a streaming writer runs past the end of the file: its last partial frame is dropped.
  if (!data_cut_by_end_of_file && data_bytes % static_cast<size_t>(frame_bytes) != 0) {
    return absl::InvalidArgumentError(absl::StrCat("corrupt WAV: the 'data' chunk holds ", data_bytes,
                                                   " bytes, not a whole number of ", frame_bytes, "-byte frames"));
  }
  const size_t n_frames = data_bytes / static_cast<size_t>(frame_bytes);
  if (n_frames == 0) return absl::InvalidArgumentError("WAV audio is empty: the 'data' chunk holds no samples");
  const double duration_s = static_cast<double>(n_frames) / fmt.sample_rate_hz;
  if (duration_s > max_duration_s) {
    return absl::InvalidArgumentError(absl::StrCat("WAV audio lasts ", duration_s, " s, more than the ", max_duration_s,
                                                   " s an utterance may last; send one command at a time"));
  }

  std::vector<float> mono(n_frames);
  for (size_t i = 0; i < n_frames; ++i) {
    float sum = 0.0f;
    for (int c = 0; c < fmt.channels; ++c) {
      const uint8_t* s = data + i * frame_bytes + c * bytes_per_sample;
      if (bytes_per_sample == 1) {
        sum += static_cast<float>(static_cast<int>(s[0]) - kUint8Midpoint) * kUint8ToInt16Scale;
      } else {
        sum += static_cast<float>(static_cast<int16_t>(ReadU16(s)));
      }
    }
    mono[i] = sum / static_cast<float>(fmt.channels);
  }
  const std::vector<float> resampled = ResampleWindowedSinc(mono, fmt.sample_rate_hz, kRecognizerSampleRateHz);
  Audio16k out;
  out.samples.reserve(resampled.size());
  for (float v : resampled) out.samples.push_back(ClampToInt16(v));
  if (out.samples.empty()) return absl::InvalidArgumentError("WAV audio is empty after resampling to 16 kHz");
  return out;
}

absl::StatusOr<Audio16k> LoadWavFile(const std::string& path, WavFormat* format_out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open WAV file '", path, "'"));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  absl::StatusOr<Audio16k> audio = ParseWav(bytes, format_out);
  if (!audio.ok()) {
    return absl::Status(audio.status().code(), absl::StrCat(path, ": ", audio.status().message()));
  }
  return audio;
}

absl::StatusOr<Audio16k> ParseRawS16le(absl::Span<const uint8_t> bytes, double max_duration_s) {
  if (bytes.empty()) return absl::InvalidArgumentError("raw audio is empty (0 bytes)");
  if (bytes.size() % 2 != 0) {
    return absl::InvalidArgumentError(absl::StrCat("raw s16le audio must have an even number of bytes, got ",
                                                   bytes.size(), " (truncated sample or wrong format?)"));
  }
  const double duration_s = static_cast<double>(bytes.size() / 2) / kRecognizerSampleRateHz;
  if (duration_s > max_duration_s) {
    return absl::InvalidArgumentError(absl::StrCat("raw audio lasts ", duration_s, " s, more than the ", max_duration_s,
                                                   " s an utterance may last; send one command at a time"));
  }
  Audio16k out;
  out.samples.resize(bytes.size() / 2);
  for (size_t i = 0; i < out.samples.size(); ++i) {
    out.samples[i] = static_cast<int16_t>(ReadU16(bytes.data() + 2 * i));
  }
  return out;
}

std::vector<uint8_t> EncodeWav16kMono(absl::Span<const int16_t> samples) {
  constexpr uint32_t kFmtChunkBytes = 16;
  constexpr uint16_t kBitsPerSample = 16;
  const uint32_t data_bytes = static_cast<uint32_t>(samples.size() * 2);
  std::vector<uint8_t> out;
  out.reserve(44 + data_bytes);
  auto put_tag = [&out](const char* tag) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(tag[i]));
  };
  auto put_u16 = [&out](uint16_t v) {
    out.push_back(static_cast<uint8_t>(v & 0xFF));
    out.push_back(static_cast<uint8_t>(v >> 8));
  };
  auto put_u32 = [&put_u16](uint32_t v) {
    put_u16(static_cast<uint16_t>(v & 0xFFFF));
    put_u16(static_cast<uint16_t>(v >> 16));
  };
  put_tag("RIFF");
  put_u32(36 + data_bytes);
  put_tag("WAVE");
  put_tag("fmt ");
  put_u32(kFmtChunkBytes);
  put_u16(kWavFormatPcm);
  put_u16(1);
  put_u32(kRecognizerSampleRateHz);
  put_u32(kRecognizerSampleRateHz * 2);
  put_u16(2);
  put_u16(kBitsPerSample);
  put_tag("data");
  put_u32(data_bytes);
  for (int16_t s : samples) put_u16(static_cast<uint16_t>(s));
  return out;
}

}  // namespace rackscan::speech
