#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_AUDIO_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_AUDIO_H_

// Audio input for the speech-command library. Everything downstream (endpointing, recognition) works on
// 16 kHz mono signed 16-bit PCM, the format the PocketSphinx en-us acoustic model was trained on; this file
// turns what operators and tools hand in (RIFF/WAVE files at any rate, mono or stereo, 8 or 16 bit, or raw
// 16 kHz mono s16le bytes) into that format.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace rackscan::speech {

// The one sample rate the recognizer accepts, in hertz.
inline constexpr int kRecognizerSampleRateHz = 16000;

// Audio in the recognizer's format: 16 kHz, mono, signed 16-bit samples.
struct Audio16k {
  std::vector<int16_t> samples;

  double DurationS() const { return static_cast<double>(samples.size()) / kRecognizerSampleRateHz; }
};

// What a WAV header said, for messages and tests.
struct WavFormat {
  int channels = 0;
  int sample_rate_hz = 0;
  int bits_per_sample = 0;
};

// Parses a RIFF/WAVE file held in memory and converts it to 16 kHz mono int16.
// Accepted: format tag 1 (PCM) or WAVE_FORMAT_EXTENSIBLE with the PCM sub-format; 8-bit (unsigned) or 16-bit
// (signed little-endian) samples; 1 or 2 channels (stereo is averaged); any sample rate from 4 kHz to
// 192 kHz (resampled by ResampleWindowedSinc below). Unknown chunks (LIST, fact, ...) are skipped.
// Returns INVALID_ARGUMENT, naming what is wrong, for: a missing RIFF/WAVE header, a missing or short `fmt `
// chunk, a missing `data` chunk, float or compressed formats, 24/32-bit samples, more than 2 channels, a
// rate out of range, a data chunk that is not a whole number of frames, and a file with no samples at all.
// A data chunk whose declared size runs past the end of the file is accepted up to the last whole frame
// (streaming writers leave the size unset) as long as some samples remain. Audio longer than
// `max_duration_s` is INVALID_ARGUMENT too, refused from the header before anything is decoded or resampled.
absl::StatusOr<Audio16k> ParseWav(absl::Span<const uint8_t> bytes, WavFormat* format_out = nullptr,
                                  double max_duration_s = std::numeric_limits<double>::infinity());

// Reads `path` and parses it with ParseWav. NOT_FOUND when the file cannot be opened.
absl::StatusOr<Audio16k> LoadWavFile(const std::string& path, WavFormat* format_out = nullptr);

// Interprets `bytes` as raw 16 kHz mono signed 16-bit little-endian PCM. INVALID_ARGUMENT for an empty
// buffer, an odd number of bytes, or more than `max_duration_s` of audio (checked before copying).
absl::StatusOr<Audio16k> ParseRawS16le(absl::Span<const uint8_t> bytes,
                                       double max_duration_s = std::numeric_limits<double>::infinity());

// Resamples mono float samples from `in_rate_hz` to `out_rate_hz` with a Hann-windowed sinc interpolator
// (kResamplerHalfTaps zero crossings on each side) whose cut-off is 0.95 x the lower of the two Nyquist
// frequencies, so downsampling does not alias. The output has round(n * out / in) samples; returns the input
// unchanged when the rates are equal. Rates must be positive (checked by the caller).
std::vector<float> ResampleWindowedSinc(const std::vector<float>& in, int in_rate_hz, int out_rate_hz);

// Writes 16 kHz mono int16 audio as a canonical 44-byte-header PCM WAV (used by tests and tools).
std::vector<uint8_t> EncodeWav16kMono(absl::Span<const int16_t> samples);

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_AUDIO_H_
