#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_ENDPOINTER_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_ENDPOINTER_H_

// Voice-activity endpointing over a chunked 16 kHz mono stream.
//
// The detector is energy based (not PocketSphinx's VAD, so that it can be tested on synthetic signals and
// tuned on its own): the stream is cut into 10 ms frames, each frame's energy in dBFS is compared with a
// noise floor (the minimum frame energy over the last `noise_window_s`), and a frame is speech when it is
// `speech_margin_db` above that floor and above `min_speech_dbfs`. In open-microphone mode an utterance
// starts after `onset_ms` of consecutive speech frames (with `pre_roll_ms` of audio kept before it) and ends
// after `hangover_ms` of non-speech. In push-to-talk mode the button is the endpointer: the utterance is all
// the audio from the press to the release (Flush), and the energy test is not used.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "services/speech_intent/audio.h"

namespace rackscan::speech {

enum class CaptureMode {
  // The operator holds a button while speaking: everything from the press to the release is one utterance,
  // pauses and the silence around the words included (as a unary request's audio). Until 2026-12-25 the
  // utterance began at the first frame the energy test took for speech and ended after the last, which in
  // noise cut quiet word starts and ends and missed some commands altogether.
  kPushToTalk,
  // The microphone is always on: utterances are cut at pauses longer than the hangover.
  kOpenMicrophone,
};

struct EndpointerOptions {
  CaptureMode mode = CaptureMode::kOpenMicrophone;
  int frame_ms = 10;                // Analysis frame length, milliseconds.
  double speech_margin_db = 10.0;   // Frame energy above the noise floor that counts as speech, dB.
  double min_speech_dbfs = -55.0;   // Frames quieter than this are never speech, dB re full scale.
  double noise_window_s = 3.0;      // Window of the running-minimum noise-floor estimate, seconds.
  int onset_ms = 50;                // Consecutive speech needed to open an utterance, milliseconds.
  int hangover_ms = 500;            // Trailing non-speech that closes an utterance (open mic), milliseconds.
  int pre_roll_ms = 200;            // Audio kept before the detected onset, milliseconds.
  int post_roll_ms = 200;           // Audio kept after the last speech frame, milliseconds (<= hangover).
  int min_utterance_ms = 150;       // Shorter speech bursts (clicks, bumps) are dropped, milliseconds.
  int max_utterance_ms = 8000;      // An utterance is closed by force at this length, milliseconds.
};

// INVALID_ARGUMENT naming the field when an option is out of range (non-positive lengths, post-roll longer
// than the hangover, ...).
absl::Status ValidateEndpointerOptions(const EndpointerOptions& options);

// One endpointed utterance. Times are seconds from the start of the stream.
struct Utterance {
  Audio16k audio;
  double start_s = 0.0;
  double end_s = 0.0;
};

// Not thread-safe: one Endpointer per stream, fed from one thread.
class Endpointer {
 public:
  // The options must have passed ValidateEndpointerOptions.
  explicit Endpointer(const EndpointerOptions& options);

  // Feeds the next chunk of any length (including 0) and returns the utterances that ended inside it (open
  // microphone, or forced ends at max_utterance_ms in both modes).
  std::vector<Utterance> Push(absl::Span<const int16_t> chunk);

  // End of stream or push-to-talk release: returns the utterance in progress (open microphone: if it had at
  // least min_utterance_ms of speech; push-to-talk: if any audio came), and resets for the next stream (the
  // noise floor is kept).
  std::optional<Utterance> Flush();

  // True while an utterance is open.
  bool InSpeech() const { return in_utterance_; }

 private:
  void ProcessFrame(absl::Span<const int16_t> frame, std::vector<Utterance>* out);
  std::optional<Utterance> CloseUtterance();
  double NoiseFloorDbfs() const;

  EndpointerOptions options_;
  size_t frame_samples_;
  std::vector<int16_t> pending_;  // Samples of the next, not yet complete frame.
  int64_t frame_index_ = 0;       // Frames processed since the stream started.
  // Running minimum of frame energies: (frame index, dBFS), increasing in both.
  std::deque<std::pair<int64_t, double>> floor_window_;
  std::deque<int16_t> history_;   // The last pre_roll_ms (+ onset) of audio, for the pre-roll.
  int onset_run_ = 0;             // Consecutive speech frames while not in an utterance.
  bool in_utterance_ = false;
  std::vector<int16_t> utterance_;
  int64_t utterance_start_sample_ = 0;
  int64_t last_speech_frame_ = 0;  // Frame index of the latest speech frame in the open utterance.
  int64_t speech_frames_ = 0;      // Speech frames in the open utterance.
};

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_ENDPOINTER_H_
