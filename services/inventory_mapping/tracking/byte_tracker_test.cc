#include "services/inventory_mapping/tracking/byte_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include "gtest/gtest.h"
#include "services/inventory_mapping/tracking/palace_reference_data.h"

namespace rackscan::tracking {
namespace {

// The reference's own regression tolerance (pixels).
constexpr float kReferenceTolerancePx = 0.01f;

std::unique_ptr<ByteTracker> MakeTracker(const ByteTrackerOptions& options = ByteTrackerOptions()) {
  absl::StatusOr<std::unique_ptr<ByteTracker>> tracker = ByteTracker::Create(options);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  return tracker.ok() ? std::move(*tracker) : nullptr;
}

Detection Box(float x_min, float y_min, float width, float height, float score, int class_id = 0) {
  return Detection{x_min, y_min, x_min + width, y_min + height, score, class_id};
}

std::vector<Track> UpdateOrDie(ByteTracker& tracker, const std::vector<Detection>& detections) {
  absl::StatusOr<std::vector<Track>> tracks = tracker.Update(detections);
  EXPECT_TRUE(tracks.ok()) << tracks.status();
  return tracks.ok() ? *tracks : std::vector<Track>();
}

TEST(ByteTrackerTest, ReproducesTheReferenceTracksOfThePalaceVideoFrameByFrame) {
  absl::StatusOr<PalaceReferenceData> data = ReadPalaceReferenceData(PalaceReferenceDataDirectory());
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_EQ(data->detections_by_frame.size(), 314u);

  // The default thresholds are the reference parameters (README of the data); the reference is the C++
  // deploy code, which matches against the boxes of the latest update, not the predictions.
  ByteTrackerOptions options;
  options.match_predicted_boxes = false;
  options.frame_rate = data->frame_rate;
  options.track_buffer = data->track_buffer;
  std::unique_ptr<ByteTracker> tracker = MakeTracker(options);
  ASSERT_NE(tracker, nullptr);

  size_t compared_boxes = 0;
  float worst_error_px = 0.0f;
  for (const auto& [frame, detections] : data->detections_by_frame) {
    const std::vector<Track> tracks = UpdateOrDie(*tracker, detections);
    std::map<int64_t, ReferenceTrackBox> expected;
    for (const ReferenceTrackBox& box : data->tracks_by_frame[frame]) expected[box.track_id] = box;
    ASSERT_EQ(tracks.size(), expected.size()) << "frame " << frame;
    for (const Track& track : tracks) {
      ASSERT_EQ(expected.count(track.id), 1u) << "frame " << frame << ": unexpected track id " << track.id;
      const ReferenceTrackBox& want = expected[track.id];
      const float errors[] = {std::abs(track.x_min - want.x), std::abs(track.y_min - want.y),
                              std::abs((track.x_max - track.x_min) - want.width),
                              std::abs((track.y_max - track.y_min) - want.height)};
      for (const float error : errors) {
        EXPECT_LE(error, kReferenceTolerancePx) << "frame " << frame << " track " << track.id;
        worst_error_px = std::max(worst_error_px, error);
      }
      EXPECT_EQ(track.state, TrackState::kTracked);
      ++compared_boxes;
    }
  }
  EXPECT_EQ(compared_boxes, 6008u);
  RecordProperty("worst_error_px", std::to_string(worst_error_px));
}

TEST(ByteTrackerTest, KeepsTheIdOfABoxMovingSteadily) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  int64_t id = 0;
  for (int frame = 0; frame < 20; ++frame) {
    const std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(100.0f + 5.0f * frame, 50.0f, 40.0f, 80.0f, 0.9f)});
    ASSERT_EQ(tracks.size(), 1u) << "frame " << frame;
    if (frame == 0) id = tracks[0].id;
    EXPECT_EQ(tracks[0].id, id);
    EXPECT_NEAR(tracks[0].x_min, 100.0f + 5.0f * frame, 2.0f);
  }
}

// A box that speeds up to 30 px/frame while 40 px wide: consecutive boxes overlap too little (IoU < 0.2)
// for the latest-update box to match, but the Kalman prediction follows it.
TEST(ByteTrackerTest, MatchingPredictedBoxesKeepsAFastBoxThatLatestUpdateBoxesLose) {
  struct Outcome {
    std::vector<int64_t> ids;
    int frames_tracked = 0;
  };
  const auto run = [](bool match_predicted_boxes) {
    ByteTrackerOptions options;
    options.match_predicted_boxes = match_predicted_boxes;
    std::unique_ptr<ByteTracker> tracker = MakeTracker(options);
    Outcome outcome;
    float x = 0.0f;
    for (int frame = 0; frame < 40; ++frame) {
      x += std::min(2.0f * frame, 30.0f);
      const std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(x, 100.0f, 40.0f, 80.0f, 0.9f)});
      outcome.frames_tracked += tracks.empty() ? 0 : 1;
      for (const Track& track : tracks) {
        if (std::find(outcome.ids.begin(), outcome.ids.end(), track.id) == outcome.ids.end()) {
          outcome.ids.push_back(track.id);
        }
      }
    }
    return outcome;
  };
  const Outcome predicted = run(true);
  EXPECT_EQ(predicted.ids, std::vector<int64_t>{1});
  EXPECT_EQ(predicted.frames_tracked, 40);
  const Outcome latest_update = run(false);
  EXPECT_LT(latest_update.frames_tracked, 30);
}

TEST(ByteTrackerTest, ConfirmsATrackBornAfterTheFirstFrameOnlyWhenSeenTwice) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  UpdateOrDie(*tracker, {});
  EXPECT_TRUE(UpdateOrDie(*tracker, {Box(10, 10, 50, 50, 0.9f)}).empty());
  const std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(11, 10, 50, 50, 0.9f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 1);
  EXPECT_EQ(tracks[0].start_frame, 2);
}

TEST(ByteTrackerTest, RemovesAnUnconfirmedTrackThatIsNotSeenAgain) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  UpdateOrDie(*tracker, {});
  UpdateOrDie(*tracker, {Box(10, 10, 50, 50, 0.9f)});
  UpdateOrDie(*tracker, {});
  EXPECT_EQ(tracker->RemovedInLastUpdate(), std::vector<int64_t>{1});
  // The same box again starts a fresh id.
  UpdateOrDie(*tracker, {Box(10, 10, 50, 50, 0.9f)});
  const std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(10, 10, 50, 50, 0.9f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 2);
}

TEST(ByteTrackerTest, ContinuesATrackWithALowScoreDetectionButNeverStartsOneFromIt) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  // 0.3 is below track_thresh: it can only be matched in the second association.
  std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(101, 100, 40, 80, 0.3f), Box(400, 100, 40, 80, 0.3f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 1);
  EXPECT_FLOAT_EQ(tracks[0].score, 0.3f);
  tracks = UpdateOrDie(*tracker, {Box(102, 100, 40, 80, 0.3f), Box(400, 100, 40, 80, 0.3f)});
  EXPECT_EQ(tracks.size(), 1u);
  // A score between track_thresh and new_track_thresh is high but too weak to start a track.
  tracks = UpdateOrDie(*tracker, {Box(103, 100, 40, 80, 0.9f), Box(400, 100, 40, 80, 0.55f)});
  tracks = UpdateOrDie(*tracker, {Box(104, 100, 40, 80, 0.9f), Box(400, 100, 40, 80, 0.55f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 1);
}

TEST(ByteTrackerTest, RefindsALostTrackWithinTheBufferAndRemovesItAfter) {
  ByteTrackerOptions options;
  options.frame_rate = 30;
  options.track_buffer = 5;  // 5 frames at 30 fps
  std::unique_ptr<ByteTracker> tracker = MakeTracker(options);
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  for (int gap = 0; gap < 4; ++gap) EXPECT_TRUE(UpdateOrDie(*tracker, {}).empty());
  ASSERT_EQ(tracker->LostTracks().size(), 1u);
  EXPECT_EQ(tracker->LostTracks()[0].state, TrackState::kLost);
  std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 1);
  EXPECT_TRUE(tracker->LostTracks().empty());

  // Now lose it for longer than the buffer: frame_id - last_frame > 5 removes it.
  for (int gap = 0; gap < 5; ++gap) UpdateOrDie(*tracker, {});
  EXPECT_EQ(tracker->LostTracks().size(), 1u);
  UpdateOrDie(*tracker, {});
  EXPECT_TRUE(tracker->LostTracks().empty());
  EXPECT_EQ(tracker->RemovedInLastUpdate(), std::vector<int64_t>{1});
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  tracks = UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].id, 2);
}

TEST(ByteTrackerTest, SwapsNoIdsWhenTwoBoxesSwapTheirOrderInTheInput) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  UpdateOrDie(*tracker, {Box(0, 0, 40, 80, 0.9f), Box(300, 0, 40, 80, 0.8f)});
  const std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(302, 0, 40, 80, 0.8f), Box(2, 0, 40, 80, 0.9f)});
  ASSERT_EQ(tracks.size(), 2u);
  for (const Track& track : tracks) EXPECT_EQ(track.id, track.x_min < 150 ? 1 : 2);
}

TEST(ByteTrackerTest, ClassAwareTrackingNeverMatchesAcrossClasses) {
  ByteTrackerOptions options;
  options.class_aware = true;
  std::unique_ptr<ByteTracker> tracker = MakeTracker(options);
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f, /*class_id=*/1)});
  std::vector<Track> tracks = UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f, /*class_id=*/2)});
  EXPECT_TRUE(tracks.empty());  // class 1 is lost, class 2 is a new unconfirmed track
  ASSERT_EQ(tracker->LostTracks().size(), 1u);
  EXPECT_EQ(tracker->LostTracks()[0].class_id, 1);

  std::unique_ptr<ByteTracker> agnostic = MakeTracker();
  UpdateOrDie(*agnostic, {Box(100, 100, 40, 80, 0.9f, 1)});
  tracks = UpdateOrDie(*agnostic, {Box(100, 100, 40, 80, 0.9f, 2)});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].class_id, 2);
}

TEST(ByteTrackerTest, RejectsANanBoxAndLeavesTheTrackerUnchanged) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)});
  Detection bad = Box(100, 100, 40, 80, 0.9f);
  bad.y_max = std::numeric_limits<float>::quiet_NaN();
  absl::StatusOr<std::vector<Track>> result = tracker->Update({Box(100, 100, 40, 80, 0.9f), bad});
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("detection 1"), std::string::npos) << result.status();
  EXPECT_EQ(tracker->frame_count(), 1);
  EXPECT_EQ(UpdateOrDie(*tracker, {Box(100, 100, 40, 80, 0.9f)}).size(), 1u);
}

TEST(ByteTrackerTest, RejectsInvertedEmptyAndHugeBoxesAndNonFiniteScores) {
  std::unique_ptr<ByteTracker> tracker = MakeTracker();
  Detection inverted{50, 10, 20, 40, 0.9f, 0};
  Detection empty{10, 10, 60, 10, 0.9f, 0};
  Detection infinite_score = Box(0, 0, 10, 10, std::numeric_limits<float>::infinity());
  Detection huge{0, 0, 1e30f, 10, 0.9f, 0};
  for (const Detection& bad : {inverted, empty, infinite_score, huge}) {
    absl::StatusOr<std::vector<Track>> result = tracker->Update({bad});
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  }
  EXPECT_EQ(tracker->frame_count(), 0);
}

TEST(ByteTrackerTest, RejectsOptionsOutOfRange) {
  const auto rejected = [](auto mutate) {
    ByteTrackerOptions options;
    mutate(options);
    absl::StatusOr<std::unique_ptr<ByteTracker>> tracker = ByteTracker::Create(options);
    return !tracker.ok() && tracker.status().code() == absl::StatusCode::kInvalidArgument;
  };
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.match_thresh = 0.0f; }));
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.match_thresh = 1.5f; }));
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.frame_rate = 0; }));
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.track_buffer = -1; }));
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.track_thresh = std::nanf(""); }));
  EXPECT_TRUE(rejected([](ByteTrackerOptions& o) { o.kalman.measurement_noise_scale = 0.0f; }));
  EXPECT_FALSE(rejected([](ByteTrackerOptions&) {}));
}

}  // namespace
}  // namespace rackscan::tracking
