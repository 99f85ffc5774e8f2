#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_BYTE_TRACKER_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_BYTE_TRACKER_H_

// ByteTrack (Zhang et al., ECCV 2022): multi-object tracking by associating every detection box, the
// low-score ones too, to Kalman-predicted tracks by IoU. Used by the inventory mapper (paper III.D,
// Algorithm 1 line 4) to give each box detection a stable id across frames.
//
// Per frame (Update):
//  1. Detections with score >= track_thresh are "high", the others "low".
//  2. Confirmed tracked tracks and lost tracks are predicted one frame ahead and matched to the high
//     detections by IoU distance (optimal assignment, gate match_thresh). A matched lost track is re-found.
//     (See match_predicted_boxes for which box the IoU uses.)
//  3. The still-unmatched tracked tracks are matched to the low detections (gate low_score_match_thresh);
//     those left over become lost.
//  4. Unconfirmed tracks (born in the previous frame) are matched to the remaining high detections
//     (gate unconfirmed_match_thresh); unmatched ones are removed.
//  5. Remaining high detections with score >= new_track_thresh start new, unconfirmed tracks (confirmed at
//     once on the very first frame). Lost tracks not seen for more than
//     frame_rate / 30 * track_buffer frames are removed.
//  6. A tracked and a lost track overlapping with IoU > 1 - duplicate_iou_distance are duplicates; the
//     younger one is dropped.
//
// Numerics follow the reference C++ implementations (single precision state, the "+1 pixel" IoU), so
// that with the default thresholds and match_predicted_boxes = false the tracker reproduces their output
// to 0.01 px (byte_tracker_test.cc on ../shared/data/bytetrack_palace).

#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "services/inventory_mapping/tracking/kalman_box_filter.h"

namespace rackscan::tracking {

// One detection box of one frame, in pixels (x right, y down): x_min < x_max, y_min < y_max.
struct Detection {
  float x_min = 0.0f;
  float y_min = 0.0f;
  float x_max = 0.0f;
  float y_max = 0.0f;
  // Detector confidence, normally in [0, 1]; compared against the thresholds below.
  float score = 0.0f;
  // The detector's class id; carried to the track (see ByteTrackerOptions::class_aware).
  int class_id = 0;
};

enum class TrackState {
  kUnspecified = 0,
  kTracked,  // matched in the latest frame
  kLost,     // not matched recently; kept for re-identification up to the track buffer
  kRemoved,  // dropped: lost for too long, an unconfirmed track that was not matched, or a duplicate
};

const char* TrackStateName(TrackState state);

struct Track {
  // Unique per tracker, starting at 1, never reused.
  int64_t id = 0;
  // The filtered box (Kalman mean after the latest update), pixels.
  float x_min = 0.0f;
  float y_min = 0.0f;
  float x_max = 0.0f;
  float y_max = 0.0f;
  // Score and class of the latest matched detection.
  float score = 0.0f;
  int class_id = 0;
  TrackState state = TrackState::kUnspecified;
  // Frames are counted from 1 by Update() calls.
  int64_t start_frame = 0;
  int64_t last_frame = 0;
  // Consecutive updates since the track was started or re-found.
  int64_t tracklet_length = 0;
};

struct ByteTrackerOptions {
  // Score (detector units) splitting high from low detections. ByteTrack deploy default 0.5.
  float track_thresh = 0.5f;
  // Minimum score (detector units) for a detection to start a new track. Default 0.6.
  float new_track_thresh = 0.6f;
  // IoU-distance gate (1 - IoU, unitless, in (0, 1]) of the first association (tracks vs high detections).
  float match_thresh = 0.8f;
  // Gate of the second association (remaining tracked tracks vs low detections). ByteTrack: 0.5.
  float low_score_match_thresh = 0.5f;
  // Gate of unconfirmed tracks vs the remaining high detections. ByteTrack: 0.7.
  float unconfirmed_match_thresh = 0.7f;
  // A tracked and a lost track closer than this IoU distance are duplicates. ByteTrack: 0.15.
  float duplicate_iou_distance = 0.15f;
  // Video frame rate in frames per second and the lost-track buffer in frames at 30 fps: a lost track is
  // removed after int(frame_rate / 30 * track_buffer) frames without a match.
  int frame_rate = 30;
  int track_buffer = 30;
  // Added to box widths and heights in the IoU (pixels). 1 is the "inclusive pixel" convention of
  // ByteTrack's bbox_overlaps (and of the reference data); 0 is the area of continuous boxes.
  float iou_pixel_offset_px = 1.0f;
  // Which track box the detections (and, for duplicates, other tracks) are compared with. true: the
  // Kalman prediction for this frame, as in ByteTrack's paper and Python code. false: the box of the
  // track's latest update, as ByteTrack's C++ deploy code does (its predict() leaves the box alone) and as
  // the reference data ../shared/data/bytetrack_palace was produced.
  bool match_predicted_boxes = true;
  // When true, a detection is never matched to a track of another class. ByteTrack is class-agnostic.
  bool class_aware = false;
  KalmanBoxFilterOptions kalman;
};

// INVALID_ARGUMENT naming the field when an option is out of range.
absl::Status ValidateByteTrackerOptions(const ByteTrackerOptions& options);

// Not thread-safe: one tracker per camera stream, called from one thread (or under a lock).
class ByteTracker {
 public:
  // INVALID_ARGUMENT for bad options.
  static absl::StatusOr<std::unique_ptr<ByteTracker>> Create(const ByteTrackerOptions& options);

  ByteTracker(const ByteTracker&) = delete;
  ByteTracker& operator=(const ByteTracker&) = delete;
  ~ByteTracker();

  // Advances one frame with that frame's detections (any order; may be empty) and returns the confirmed
  // tracks matched in this frame (state kTracked), in the tracker's internal order. INVALID_ARGUMENT for a
  // box with a non-finite coordinate or one beyond +-1e6 px, x_max <= x_min or y_max <= y_min, or a
  // non-finite score; the tracker is then left unchanged (the frame is not counted).
  absl::StatusOr<std::vector<Track>> Update(const std::vector<Detection>& detections);

  // Tracks currently lost (kept for re-identification), ordered by id, with their last filtered box.
  std::vector<Track> LostTracks() const;
  // Ids of the tracks removed during the latest Update().
  const std::vector<int64_t>& RemovedInLastUpdate() const { return removed_in_last_update_; }
  // Number of Update() calls accepted so far.
  int64_t frame_count() const { return frame_id_; }

 private:
  struct TrackRecord;

  explicit ByteTracker(const ByteTrackerOptions& options);
  void Remove(TrackRecord* track);

  ByteTrackerOptions options_;
  KalmanBoxFilter kalman_filter_;
  int64_t max_frames_lost_ = 0;
  int64_t frame_id_ = 0;
  int64_t last_track_id_ = 0;
  // Every live (tracked or lost) track by id; tracked_ and lost_ point into it.
  std::unordered_map<int64_t, std::unique_ptr<TrackRecord>> records_;
  std::vector<TrackRecord*> tracked_;  // confirmed and unconfirmed tracks in state kTracked
  std::vector<TrackRecord*> lost_;     // ordered by id
  std::vector<int64_t> removed_in_last_update_;
};

}  // namespace rackscan::tracking

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_BYTE_TRACKER_H_
