#include "services/speech_intent/endpointer.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::speech {
namespace {

constexpr double kInt16FullScale = 32768.0;
// Energy of digital silence, dBFS; keeps log10 finite.
constexpr double kSilenceDbfs = -120.0;
constexpr int kMsPerS = 1000;

int MsToFrames(int ms, int frame_ms) { return std::max(1, (ms + frame_ms - 1) / frame_ms); }

double FrameDbfs(absl::Span<const int16_t> frame) {
  double sum = 0.0;
  for (int16_t s : frame) sum += static_cast<double>(s) * s;
  const double mean = sum / static_cast<double>(frame.size()) / (kInt16FullScale * kInt16FullScale);
  return mean > 0.0 ? std::max(kSilenceDbfs, 10.0 * std::log10(mean)) : kSilenceDbfs;
}

}  // namespace

absl::Status ValidateEndpointerOptions(const EndpointerOptions& o) {
  auto bad = [](const char* field, const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("EndpointerOptions.", field, " ", why));
  };
  if (o.frame_ms <= 0 || o.frame_ms > 100) return bad("frame_ms", "must be within 1..100 ms");
  if (!(o.speech_margin_db > 0.0) || !std::isfinite(o.speech_margin_db)) return bad("speech_margin_db", "must be > 0 dB");
  if (!std::isfinite(o.min_speech_dbfs) || o.min_speech_dbfs > 0.0) return bad("min_speech_dbfs", "must be <= 0 dBFS");
  if (!(o.noise_window_s > 0.0) || !std::isfinite(o.noise_window_s)) return bad("noise_window_s", "must be > 0 s");
  if (o.onset_ms <= 0) return bad("onset_ms", "must be > 0 ms");
  if (o.hangover_ms <= 0) return bad("hangover_ms", "must be > 0 ms");
  if (o.pre_roll_ms < 0) return bad("pre_roll_ms", "must be >= 0 ms");
  if (o.post_roll_ms < 0 || o.post_roll_ms > o.hangover_ms) return bad("post_roll_ms", "must be within 0..hangover_ms");
  if (o.min_utterance_ms < 0) return bad("min_utterance_ms", "must be >= 0 ms");
  if (o.max_utterance_ms <= o.min_utterance_ms) return bad("max_utterance_ms", "must exceed min_utterance_ms");
  return absl::OkStatus();
}

Endpointer::Endpointer(const EndpointerOptions& options)
    : options_(options), frame_samples_(static_cast<size_t>(kRecognizerSampleRateHz * options.frame_ms / kMsPerS)) {}

double Endpointer::NoiseFloorDbfs() const { return floor_window_.empty() ? kSilenceDbfs : floor_window_.front().second; }

std::vector<Utterance> Endpointer::Push(absl::Span<const int16_t> chunk) {
  std::vector<Utterance> out;
  size_t i = 0;
  while (i < chunk.size()) {
    const size_t take = std::min(frame_samples_ - pending_.size(), chunk.size() - i);
    pending_.insert(pending_.end(), chunk.begin() + i, chunk.begin() + i + take);
    i += take;
    if (pending_.size() == frame_samples_) {
      ProcessFrame(pending_, &out);
      pending_.clear();
    }
  }
  return out;
}

void Endpointer::ProcessFrame(absl::Span<const int16_t> frame, std::vector<Utterance>* out) {
  const double energy = FrameDbfs(frame);
  const int64_t window_frames =
      std::max<int64_t>(1, std::llround(options_.noise_window_s * kMsPerS / options_.frame_ms));
  while (!floor_window_.empty() && floor_window_.back().second >= energy) floor_window_.pop_back();
  floor_window_.emplace_back(frame_index_, energy);
  while (floor_window_.front().first <= frame_index_ - window_frames) floor_window_.pop_front();
  const bool speech = energy >= NoiseFloorDbfs() + options_.speech_margin_db && energy >= options_.min_speech_dbfs;
  const size_t max_samples =
      static_cast<size_t>(kRecognizerSampleRateHz) * static_cast<size_t>(options_.max_utterance_ms) / kMsPerS;
  if (options_.mode == CaptureMode::kPushToTalk) {
    // The button is the endpointer: all audio from the press to the release is the utterance.
    if (!in_utterance_) {
      in_utterance_ = true;
      utterance_start_sample_ = frame_index_ * static_cast<int64_t>(frame_samples_);
    }
    utterance_.insert(utterance_.end(), frame.begin(), frame.end());
    if (utterance_.size() >= max_samples) {
      std::optional<Utterance> u = CloseUtterance();
      if (u.has_value()) out->push_back(std::move(*u));
    }
    ++frame_index_;
    return;
  }

  const int onset_frames = MsToFrames(options_.onset_ms, options_.frame_ms);
  const size_t history_samples =
      static_cast<size_t>(MsToFrames(options_.pre_roll_ms, options_.frame_ms) + onset_frames) * frame_samples_;
  if (!in_utterance_) {
    history_.insert(history_.end(), frame.begin(), frame.end());
    while (history_.size() > history_samples) history_.pop_front();
    onset_run_ = speech ? onset_run_ + 1 : 0;
    if (onset_run_ >= onset_frames) {
      in_utterance_ = true;
      utterance_.assign(history_.begin(), history_.end());
      history_.clear();
      utterance_start_sample_ = (frame_index_ + 1) * static_cast<int64_t>(frame_samples_) -
                                static_cast<int64_t>(utterance_.size());
      last_speech_frame_ = frame_index_;
      speech_frames_ = onset_run_;
    }
  } else {
    utterance_.insert(utterance_.end(), frame.begin(), frame.end());
    if (speech) {
      last_speech_frame_ = frame_index_;
      ++speech_frames_;
    }
    const bool hangover_over = options_.mode == CaptureMode::kOpenMicrophone &&
                               frame_index_ - last_speech_frame_ >= MsToFrames(options_.hangover_ms, options_.frame_ms);
    const bool too_long = utterance_.size() >= max_samples;
    if (hangover_over || too_long) {
      if (too_long) last_speech_frame_ = frame_index_;  // Keep everything up to the forced cut.
      std::optional<Utterance> u = CloseUtterance();
      if (u.has_value()) out->push_back(std::move(*u));
    }
  }
  ++frame_index_;
}

std::optional<Utterance> Endpointer::CloseUtterance() {
  std::optional<Utterance> result;
  if (options_.mode == CaptureMode::kPushToTalk && !utterance_.empty()) {
    Utterance u;
    u.audio.samples.assign(utterance_.begin(), utterance_.end());
    u.start_s = static_cast<double>(utterance_start_sample_) / kRecognizerSampleRateHz;
    u.end_s = u.start_s + u.audio.DurationS();
    result = std::move(u);
  } else if (options_.mode == CaptureMode::kOpenMicrophone &&
             speech_frames_ * options_.frame_ms >= options_.min_utterance_ms) {
    const int64_t post_roll = static_cast<int64_t>(kRecognizerSampleRateHz) * options_.post_roll_ms / kMsPerS;
    const int64_t end_sample = (last_speech_frame_ + 1) * static_cast<int64_t>(frame_samples_) + post_roll;
    const size_t keep = static_cast<size_t>(
        std::clamp<int64_t>(end_sample - utterance_start_sample_, 0, static_cast<int64_t>(utterance_.size())));
    Utterance u;
    u.audio.samples.assign(utterance_.begin(), utterance_.begin() + keep);
    u.start_s = static_cast<double>(utterance_start_sample_) / kRecognizerSampleRateHz;
    u.end_s = u.start_s + u.audio.DurationS();
    result = std::move(u);
  }
  in_utterance_ = false;
  onset_run_ = 0;
  speech_frames_ = 0;
  utterance_.clear();
  history_.clear();
  return result;
}

std::optional<Utterance> Endpointer::Flush() {
  if (options_.mode == CaptureMode::kPushToTalk && !pending_.empty()) {
    // The release's last partial frame belongs to the utterance too.
    if (!in_utterance_) {
      in_utterance_ = true;
      utterance_start_sample_ = frame_index_ * static_cast<int64_t>(frame_samples_);
    }
    utterance_.insert(utterance_.end(), pending_.begin(), pending_.end());
  }
  pending_.clear();
  if (!in_utterance_) {
    onset_run_ = 0;
    history_.clear();
    return std::nullopt;
  }
  return CloseUtterance();
}

}  // namespace rackscan::speech
