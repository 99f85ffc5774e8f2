#include "services/inventory_mapping/tracking/byte_tracker.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "services/inventory_mapping/tracking/linear_assignment.h"

namespace rackscan::tracking {
namespace {

// ByteTrack's track buffer is given for 30 fps video.
constexpr double kReferenceFrameRateHz = 30.0;
// Largest box coordinate accepted (pixels): far beyond any image, small enough that areas stay finite in float.
constexpr float kMaxCoordinatePx = 1e6f;
// Upper bound on the lost-track buffer (frames), so a typo cannot keep every track forever.
constexpr int64_t kMaxTrackBufferFrames = 100000;

// Top-left corner, width and height in pixels.
struct Tlwh {
  float x = 0.0f;
  float y = 0.0f;
  float width = 0.0f;
  float height = 0.0f;
};

Tlwh TlwhFromDetection(const Detection& detection) {
  return Tlwh{detection.x_min, detection.y_min, detection.x_max - detection.x_min, detection.y_max - detection.y_min};
}

Tlwh TlwhFromMean(const KalmanBoxFilter::Mean& mean) {
  Tlwh box;
  box.width = mean(2) * mean(3);
  box.height = mean(3);
  box.x = mean(0) - box.width / 2;
  box.y = mean(1) - box.height / 2;
  return box;
}

KalmanBoxFilter::Measurement XyahFromTlwh(const Tlwh& box) {
  return KalmanBoxFilter::Measurement(box.x + box.width / 2, box.y + box.height / 2, box.width / box.height,
                                      box.height);
}

// Intersection over union with `offset_px` added to every extent (the "+1 pixel" convention for 1).
float Iou(const Tlwh& a, const Tlwh& b, float offset_px) {
  const float a_x2 = a.x + a.width;
  const float a_y2 = a.y + a.height;
  const float b_x2 = b.x + b.width;
  const float b_y2 = b.y + b.height;
  const float intersection_width = std::min(a_x2, b_x2) - std::max(a.x, b.x) + offset_px;
  if (intersection_width <= 0.0f) return 0.0f;
  const float intersection_height = std::min(a_y2, b_y2) - std::max(a.y, b.y) + offset_px;
  if (intersection_height <= 0.0f) return 0.0f;
  const float intersection = intersection_width * intersection_height;
  const float area_a = (a_x2 - a.x + offset_px) * (a_y2 - a.y + offset_px);
  const float area_b = (b_x2 - b.x + offset_px) * (b_y2 - b.y + offset_px);
  return intersection / (area_a + area_b - intersection);
}

absl::Status CheckGate(const char* name, float value) {
  if (!std::isfinite(value) || value <= 0.0f || value > 1.0f) {
    return absl::InvalidArgumentError(
        absl::StrCat("ByteTrackerOptions.", name, " is an IoU distance and must be in (0, 1], got ", value));
  }
  return absl::OkStatus();
}

absl::Status ValidateDetection(const Detection& detection, size_t index) {
  const float values[] = {detection.x_min, detection.y_min, detection.x_max, detection.y_max, detection.score};
  for (const float value : values) {
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat("detection ", index, " has a non-finite box coordinate or score (",
                                                     detection.x_min, ", ", detection.y_min, ", ", detection.x_max,
                                                     ", ", detection.y_max, ", score ", detection.score, ")"));
    }
  }
  for (const float coordinate : {detection.x_min, detection.y_min, detection.x_max, detection.y_max}) {
    if (std::abs(coordinate) > kMaxCoordinatePx) {
      return absl::InvalidArgumentError(absl::StrCat("detection ", index, " has a coordinate of ", coordinate,
                                                     " px, beyond the accepted +-", kMaxCoordinatePx, " px"));
    }
  }
  if (!(detection.x_max > detection.x_min) || !(detection.y_max > detection.y_min)) {
    return absl::InvalidArgumentError(absl::StrCat("detection ", index, " has an empty or inverted box: x ",
                                                   detection.x_min, "..", detection.x_max, ", y ", detection.y_min,
                                                   "..", detection.y_max, " (need x_min < x_max, y_min < y_max)"));
  }
  return absl::OkStatus();
}

}  // namespace

const char* TrackStateName(TrackState state) {
  switch (state) {
    case TrackState::kTracked:
      return "tracked";
    case TrackState::kLost:
      return "lost";
    case TrackState::kRemoved:
      return "removed";
    case TrackState::kUnspecified:
      break;
  }
  return "unspecified";
}

struct ByteTracker::TrackRecord {
  int64_t id = 0;
  KalmanBoxFilter::State filter_state;
  float score = 0.0f;
  int class_id = 0;
  TrackState state = TrackState::kTracked;
  // False until the track is matched in a second frame (or it was born on the first frame).
  bool confirmed = false;
  int64_t start_frame = 0;
  int64_t last_frame = 0;
  int64_t tracklet_length = 0;

  // The current Kalman mean as a box: predicted for the frame between Predict() and Update().
  Tlwh Box() const { return TlwhFromMean(filter_state.mean); }
  // The box as of the latest Kalman initiate or update (not moved by later predictions).
  Tlwh updated_box;

  Track ToTrack() const {
    const Tlwh box = Box();
    Track track;
    track.id = id;
    track.x_min = box.x;
    track.y_min = box.y;
    track.x_max = box.x + box.width;
    track.y_max = box.y + box.height;
    track.score = score;
    track.class_id = class_id;
    track.state = state;
    track.start_frame = start_frame;
    track.last_frame = last_frame;
    track.tracklet_length = tracklet_length;
    return track;
  }
};

absl::Status ValidateByteTrackerOptions(const ByteTrackerOptions& options) {
  if (!std::isfinite(options.track_thresh)) {
    return absl::InvalidArgumentError("ByteTrackerOptions.track_thresh must be finite");
  }
  if (!std::isfinite(options.new_track_thresh)) {
    return absl::InvalidArgumentError("ByteTrackerOptions.new_track_thresh must be finite");
  }
  if (auto status = CheckGate("match_thresh", options.match_thresh); !status.ok()) return status;
  if (auto status = CheckGate("low_score_match_thresh", options.low_score_match_thresh); !status.ok()) return status;
  if (auto status = CheckGate("unconfirmed_match_thresh", options.unconfirmed_match_thresh); !status.ok()) {
    return status;
  }
  if (auto status = CheckGate("duplicate_iou_distance", options.duplicate_iou_distance); !status.ok()) return status;
  if (options.frame_rate <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("ByteTrackerOptions.frame_rate must be > 0 frames per second, got ", options.frame_rate));
  }
  if (options.track_buffer < 0 ||
      options.frame_rate / kReferenceFrameRateHz * options.track_buffer > kMaxTrackBufferFrames) {
    return absl::InvalidArgumentError(absl::StrCat("ByteTrackerOptions.track_buffer must be >= 0 and give at most ",
                                                   kMaxTrackBufferFrames, " frames, got ", options.track_buffer));
  }
  if (!std::isfinite(options.iou_pixel_offset_px) || options.iou_pixel_offset_px < 0.0f) {
    return absl::InvalidArgumentError(
        absl::StrCat("ByteTrackerOptions.iou_pixel_offset_px must be >= 0 px, got ", options.iou_pixel_offset_px));
  }
  return ValidateKalmanBoxFilterOptions(options.kalman);
}

absl::StatusOr<std::unique_ptr<ByteTracker>> ByteTracker::Create(const ByteTrackerOptions& options) {
  if (auto status = ValidateByteTrackerOptions(options); !status.ok()) return status;
  return std::unique_ptr<ByteTracker>(new ByteTracker(options));
}

ByteTracker::ByteTracker(const ByteTrackerOptions& options)
    : options_(options),
      kalman_filter_(options.kalman),
      max_frames_lost_(static_cast<int64_t>(options.frame_rate / kReferenceFrameRateHz * options.track_buffer)) {}

ByteTracker::~ByteTracker() = default;

void ByteTracker::Remove(TrackRecord* track) {
  // The record itself is freed at the end of Update(), once no list points to it any more.
  track->state = TrackState::kRemoved;
  removed_in_last_update_.push_back(track->id);
}

absl::StatusOr<std::vector<Track>> ByteTracker::Update(const std::vector<Detection>& detections) {
  for (size_t i = 0; i < detections.size(); ++i) {
    if (auto status = ValidateDetection(detections[i], i); !status.ok()) return status;
  }
  ++frame_id_;
  removed_in_last_update_.clear();

  // Step 1: split the detections by score.
  std::vector<const Detection*> high_detections;
  std::vector<const Detection*> low_detections;
  for (const Detection& detection : detections) {
    (detection.score >= options_.track_thresh ? high_detections : low_detections).push_back(&detection);
  }

  std::vector<TrackRecord*> unconfirmed;
  std::vector<TrackRecord*> pool;
  for (TrackRecord* track : tracked_) (track->confirmed ? pool : unconfirmed).push_back(track);
  pool.insert(pool.end(), lost_.begin(), lost_.end());
  for (TrackRecord* track : pool) {
    // A lost track coasts with its height velocity frozen (ByteTrack).
    if (track->state != TrackState::kTracked) track->filter_state.mean(7) = 0.0f;
    kalman_filter_.Predict(&track->filter_state);
  }

  // ByteTrack's Python code compares detections with the predicted boxes; its C++ deploy code (and the
  // reference data) with the boxes of the latest update.
  const auto association_box = [this](const TrackRecord& track) {
    return options_.match_predicted_boxes ? track.Box() : track.updated_box;
  };
  const auto iou_distances = [this, &association_box](const std::vector<TrackRecord*>& tracks,
                                                      const std::vector<const Detection*>& dets) {
    Eigen::MatrixXd cost(tracks.size(), dets.size());
    for (size_t t = 0; t < tracks.size(); ++t) {
      const Tlwh track_box = association_box(*tracks[t]);
      for (size_t d = 0; d < dets.size(); ++d) {
        const bool other_class = options_.class_aware && tracks[t]->class_id != dets[d]->class_id;
        const float iou =
            other_class ? 0.0f : Iou(track_box, TlwhFromDetection(*dets[d]), options_.iou_pixel_offset_px);
        cost(t, d) = static_cast<double>(1.0f - iou);
      }
    }
    return cost;
  };
  const auto apply_detection = [this](const Detection& detection, TrackRecord* track) {
    kalman_filter_.Update(XyahFromTlwh(TlwhFromDetection(detection)), &track->filter_state);
    track->score = detection.score;
    track->class_id = detection.class_id;
    track->last_frame = frame_id_;
    track->confirmed = true;
    track->updated_box = track->Box();
  };

  std::vector<TrackRecord*> now_tracked;
  std::vector<TrackRecord*> refound;
  std::vector<TrackRecord*> now_lost;

  // Step 2: pool vs high detections.
  absl::StatusOr<GatedAssignment> first =
      SolveGatedAssignment(iou_distances(pool, high_detections), options_.match_thresh);
  if (!first.ok()) return first.status();
  for (const auto& [t, d] : first->matches) {
    TrackRecord* track = pool[t];
    if (track->state == TrackState::kTracked) {
      apply_detection(*high_detections[d], track);
      ++track->tracklet_length;
      now_tracked.push_back(track);
    } else {
      apply_detection(*high_detections[d], track);
      track->state = TrackState::kTracked;
      track->tracklet_length = 0;
      refound.push_back(track);
    }
  }
  std::vector<const Detection*> remaining_high;
  for (const int d : first->unmatched_cols) remaining_high.push_back(high_detections[d]);
  std::vector<TrackRecord*> remaining_tracked;
  for (const int t : first->unmatched_rows) {
    if (pool[t]->state == TrackState::kTracked) remaining_tracked.push_back(pool[t]);
  }

  // Step 3: remaining tracked tracks vs low detections.
  absl::StatusOr<GatedAssignment> second =
      SolveGatedAssignment(iou_distances(remaining_tracked, low_detections), options_.low_score_match_thresh);
  if (!second.ok()) return second.status();
  for (const auto& [t, d] : second->matches) {
    apply_detection(*low_detections[d], remaining_tracked[t]);
    ++remaining_tracked[t]->tracklet_length;
    now_tracked.push_back(remaining_tracked[t]);
  }
  for (const int t : second->unmatched_rows) {
    remaining_tracked[t]->state = TrackState::kLost;
    now_lost.push_back(remaining_tracked[t]);
  }

  // Step 4: unconfirmed tracks vs the remaining high detections; then new tracks.
  absl::StatusOr<GatedAssignment> third =
      SolveGatedAssignment(iou_distances(unconfirmed, remaining_high), options_.unconfirmed_match_thresh);
  if (!third.ok()) return third.status();
  for (const auto& [t, d] : third->matches) {
    apply_detection(*remaining_high[d], unconfirmed[t]);
    ++unconfirmed[t]->tracklet_length;
    now_tracked.push_back(unconfirmed[t]);
  }
  for (const int t : third->unmatched_rows) {
    Remove(unconfirmed[t]);
  }
  for (const int d : third->unmatched_cols) {
    const Detection& detection = *remaining_high[d];
    if (detection.score < options_.new_track_thresh) continue;
    auto record = std::make_unique<TrackRecord>();
    record->id = ++last_track_id_;
    record->filter_state = kalman_filter_.Initiate(XyahFromTlwh(TlwhFromDetection(detection)));
    record->score = detection.score;
    record->class_id = detection.class_id;
    record->state = TrackState::kTracked;
    record->confirmed = frame_id_ == 1;
    record->updated_box = record->Box();
    record->start_frame = frame_id_;
    record->last_frame = frame_id_;
    now_tracked.push_back(record.get());
    records_.emplace(record->id, std::move(record));
  }

  // Step 5: forget tracks lost for too long.
  for (TrackRecord* track : lost_) {
    if (track->state == TrackState::kLost && frame_id_ - track->last_frame > max_frames_lost_) {
      Remove(track);
    }
  }

  std::vector<TrackRecord*> tracked = std::move(now_tracked);
  tracked.insert(tracked.end(), refound.begin(), refound.end());
  std::vector<TrackRecord*> lost;
  for (TrackRecord* track : lost_) {
    if (track->state == TrackState::kLost) lost.push_back(track);
  }
  lost.insert(lost.end(), now_lost.begin(), now_lost.end());
  std::sort(lost.begin(), lost.end(), [](const TrackRecord* a, const TrackRecord* b) { return a->id < b->id; });

  // Step 6: a tracked and a lost track on the same object: keep the one tracked for longer.
  std::vector<char> drop_tracked(tracked.size(), 0);
  std::vector<char> drop_lost(lost.size(), 0);
  for (size_t t = 0; t < tracked.size(); ++t) {
    const Tlwh tracked_box = association_box(*tracked[t]);
    for (size_t l = 0; l < lost.size(); ++l) {
      const float distance = 1.0f - Iou(tracked_box, association_box(*lost[l]), options_.iou_pixel_offset_px);
      if (!(distance < options_.duplicate_iou_distance)) continue;
      const int64_t tracked_age = tracked[t]->last_frame - tracked[t]->start_frame;
      const int64_t lost_age = lost[l]->last_frame - lost[l]->start_frame;
      (tracked_age > lost_age ? drop_lost[l] : drop_tracked[t]) = 1;
    }
  }
  tracked_.clear();
  lost_.clear();
  for (size_t t = 0; t < tracked.size(); ++t) {
    if (drop_tracked[t]) {
      Remove(tracked[t]);
    } else {
      tracked_.push_back(tracked[t]);
    }
  }
  for (size_t l = 0; l < lost.size(); ++l) {
    if (drop_lost[l]) {
      Remove(lost[l]);
    } else {
      lost_.push_back(lost[l]);
    }
  }

  for (const int64_t id : removed_in_last_update_) records_.erase(id);

  std::vector<Track> output;
  output.reserve(tracked_.size());
  for (const TrackRecord* track : tracked_) {
    if (track->confirmed) output.push_back(track->ToTrack());
  }
  return output;
}

std::vector<Track> ByteTracker::LostTracks() const {
  std::vector<Track> tracks;
  tracks.reserve(lost_.size());
  for (const TrackRecord* track : lost_) tracks.push_back(track->ToTrack());
  return tracks;
}

}  // namespace rackscan::tracking
