#include "services/inventory_mapping/map/map_creator.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/inventory_mapping/map/synthetic_scene.h"

namespace rackscan::mapping {
namespace {

using ::testing::ElementsAre;
using testing::LookingCameraPose;
using testing::MakeFrame;
using testing::ObserveBox;
using testing::SyntheticCamera;

constexpr double kCuboidToleranceM = 0.04;
constexpr int kPointsPerTrack = 300;
constexpr double kNoiseM = 0.005;
constexpr uint32_t kSeed = 20240611;
constexpr int64_t kFrameStepNs = 100'000'000;

Cuboid Box(double x, double y, double z, double length, double width, double height, double yaw = 0.0) {
  Cuboid box;
  box.center_m = Eigen::Vector3d(x, y, z);
  box.size_m = Eigen::Vector3d(length, width, height);
  box.yaw_rad = yaw;
  return box;
}

// Feeds the map one frame of `vehicle` in which the given boxes are seen with the given track ids.
class Feeder {
 public:
  explicit Feeder(MapCreator* map, std::vector<Cuboid> boxes) : map_(map), boxes_(std::move(boxes)) {}

  MapUpdate See(const std::string& vehicle, const Rigid3& camera_pose, const std::vector<int>& targets,
                const std::vector<int64_t>& track_ids, float confidence) {
    FrameObservation frame = MakeFrame(vehicle, stamp_ns_ += kFrameStepNs, camera_pose, camera_);
    for (size_t i = 0; i < targets.size(); ++i) {
      auto track = ObserveBox(boxes_, targets[i], camera_pose, camera_, track_ids[i], confidence, kPointsPerTrack,
                              kNoiseM, &rng_);
      EXPECT_TRUE(track.has_value()) << "box " << targets[i] << " is not visible from the test pose";
      if (track) frame.tracks.push_back(std::move(*track));
    }
    absl::StatusOr<MapUpdate> update = map_->Update(frame);
    EXPECT_TRUE(update.ok()) << update.status();
    return update.ok() ? *update : MapUpdate{};
  }

  // An empty frame: the vehicle is there, no detections.
  MapUpdate Pass(const std::string& vehicle, const Rigid3& camera_pose) {
    absl::StatusOr<MapUpdate> update =
        map_->Update(MakeFrame(vehicle, stamp_ns_ += kFrameStepNs, camera_pose, camera_));
    EXPECT_TRUE(update.ok()) << update.status();
    return update.ok() ? *update : MapUpdate{};
  }

  const SyntheticCamera& camera() const { return camera_; }
  std::mt19937* rng() { return &rng_; }

 private:
  MapCreator* map_;
  std::vector<Cuboid> boxes_;
  SyntheticCamera camera_;
  std::mt19937 rng_{kSeed};
  int64_t stamp_ns_ = 0;
};

Rigid3 CameraAt(double x, double y, double yaw = 0.0, double height = 0.6) {
  return LookingCameraPose(Eigen::Vector3d(x, y, height), yaw);
}

// Feeds a fresh frame holding one track to `map`; the update (empty, with a test failure, when refused).
MapUpdate UpdateWithOneTrack(MapCreator* map, const Rigid3& pose, const SyntheticCamera& camera,
                             const TrackObservation& track) {
  FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
  frame.tracks.push_back(track);
  absl::StatusOr<MapUpdate> update = map->Update(frame);
  EXPECT_TRUE(update.ok()) << update.status();
  return update.ok() ? *update : MapUpdate{};
}

// Yaw folded into (-45, 45] degrees, as the map reports it.
double FoldedYaw(double yaw) { return std::remainder(yaw, M_PI / 2.0); }

TEST(MapCreatorTest, FrontFaceSeenInFiveFramesFromAMovingCameraBecomesOneCertainObject) {
  MapCreatorOptions options;
  MapCreator map(options);
  // Front face at x = 2.75, 0.6 wide, 0.4 high; the box is 0.5 deep, more than one face reveals.
  Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  for (int frame = 0; frame < 5; ++frame) {
    const MapUpdate update = feeder.See("agv1", CameraAt(1.0 + 0.1 * frame, -0.1 + 0.05 * frame), {0}, {7}, 0.9f);
    ASSERT_EQ(update.tracks.size(), 1u);
    EXPECT_EQ(update.tracks[0].skip_reason, SkipReason::kNone) << update.tracks[0].detail;
    if (frame == 0) {
      EXPECT_THAT(update.added_ids, ElementsAre(1));
    } else {
      EXPECT_THAT(update.updated_ids, ElementsAre(1));
      EXPECT_TRUE(update.added_ids.empty());
    }
  }
  ASSERT_EQ(map.objects().size(), 1u);
  const MapObject& object = map.objects()[0];
  EXPECT_EQ(object.id, 1);
  EXPECT_EQ(object.kind, UncertaintyKind::kCertain);
  EXPECT_EQ(object.observations, 5);
  EXPECT_FLOAT_EQ(object.confidence, 0.9f);
  EXPECT_THAT(object.vehicle_ids, ElementsAre("agv1"));
  EXPECT_NEAR(FoldedYaw(object.cuboid.yaw_rad), 0.0, 0.03);
  // The face is seen, the depth is the minimum depth behind it (away from the camera).
  EXPECT_NEAR(object.cuboid.center_m.x() - 0.5 * object.cuboid.size_m.x(), 2.75, kCuboidToleranceM);
  EXPECT_NEAR(object.cuboid.size_m.x(), options.min_object_depth_m, kCuboidToleranceM);
  EXPECT_NEAR(object.cuboid.center_m.y(), 0.0, kCuboidToleranceM);
  EXPECT_NEAR(object.cuboid.size_m.y(), 0.6, kCuboidToleranceM);
  EXPECT_NEAR(object.cuboid.center_m.z(), 0.5, kCuboidToleranceM);
  EXPECT_NEAR(object.cuboid.size_m.z(), 0.4, kCuboidToleranceM);
  EXPECT_GT(object.points_world.size(), 50u);
}

TEST(MapCreatorTest, BoxSeenAgainAfterARevisitWithAnotherTrackIdIsMergedNotDoubleCounted) {
  MapCreator map(MapCreatorOptions{});
  Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  for (int frame = 0; frame < 3; ++frame) feeder.See("agv1", CameraAt(1.2 + 0.1 * frame, 0.0), {0}, {3}, 0.9f);
  // The vehicle drives away, comes back from the side at an angle, the tracker gives a new id.
  feeder.Pass("agv1", CameraAt(-5.0, 4.0, M_PI));
  const Rigid3 revisit = CameraAt(1.4, 0.45, std::atan2(-0.45, 1.35));
  const MapUpdate update = feeder.See("agv1", revisit, {0}, {41}, 0.8f);
  ASSERT_EQ(update.tracks.size(), 1u);
  EXPECT_EQ(update.tracks[0].decision, TrackDecision::kMerged) << update.tracks[0].detail;
  EXPECT_EQ(update.tracks[0].object_id, 1);
  EXPECT_TRUE(update.added_ids.empty());
  EXPECT_EQ(map.certain_count(), 1);
  EXPECT_EQ(map.objects()[0].observations, 4);
  EXPECT_EQ(map.objects()[0].tracks.size(), 2u);
  EXPECT_NEAR(map.objects()[0].cuboid.center_m.y(), 0.0, 0.1);
}

// A (vehicle, track) pair not reported for track_key_retention_s of its vehicle's frames is forgotten: the
// object no longer lists it (nor do the owner tables, which nothing outside shows), so a long session does not
// keep an entry per track ever seen. A pair still being reported, or another vehicle's, is kept.
TEST(MapCreatorTest, TracksNotReportedForTheRetentionAreForgotten) {
  MapCreatorOptions options;
  options.track_key_retention_s = 1.0;
  MapCreator map(options);
  Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4), Box(3.0, 3.0, 0.5, 0.5, 0.6, 0.4)});
  feeder.See("agv1", CameraAt(1.5, -0.3), {0}, {3}, 0.9f);
  feeder.See("agv2", CameraAt(1.5, 3.0), {1}, {8}, 0.9f);
  ASSERT_EQ(map.objects().size(), 2u);
  ASSERT_EQ(map.objects()[0].tracks.size(), 1u);
  // agv1 drives on, its track 3 gone, for more than the retention and more than a sweep's frames; agv2 sends
  // nothing more.
  const int frames = static_cast<int>(2.0 * 1e9 / kFrameStepNs) + 100;
  for (int frame = 0; frame < frames; ++frame) feeder.Pass("agv1", CameraAt(-5.0, 4.0, M_PI));
  EXPECT_TRUE(map.objects()[0].tracks.empty());
  EXPECT_EQ(map.objects()[1].tracks.size(), 1u) << "agv2's own frames have not moved on";
  EXPECT_EQ(map.certain_count(), 2) << "forgetting a track forgets no box";
  // The box is still merged into when agv1 sees it again with a new track.
  const MapUpdate again = feeder.See("agv1", CameraAt(1.6, -0.2), {0}, {90}, 0.9f);
  ASSERT_EQ(again.tracks.size(), 1u);
  EXPECT_EQ(again.tracks[0].decision, TrackDecision::kMerged) << again.tracks[0].detail;
  EXPECT_EQ(map.certain_count(), 2);
}

TEST(MapCreatorTest, TwoVehiclesSeeingTheSameBoxGiveOneObject) {
  MapCreator map(MapCreatorOptions{});
  Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4), Box(3.0, 3.0, 0.5, 0.5, 0.6, 0.4)});
  feeder.See("agv1", CameraAt(1.5, -0.3), {0}, {1}, 0.9f);
  feeder.See("agv2", CameraAt(1.2, 0.4, -0.2), {0}, {5}, 0.85f);
  feeder.See("agv1", CameraAt(1.6, -0.2), {0}, {1}, 0.9f);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_THAT(map.objects()[0].vehicle_ids, ElementsAre("agv1", "agv2"));
  EXPECT_EQ(map.objects()[0].observations, 3);
  // Track ids are per vehicle: agv2's track 1 on another box is another object.
  const MapUpdate update = feeder.See("agv2", CameraAt(1.5, 3.0), {1}, {1}, 0.9f);
  EXPECT_EQ(update.tracks[0].decision, TrackDecision::kAdded);
  EXPECT_EQ(map.certain_count(), 2);
}

// A rack is open to two aisles: the same 0.75 m deep box is seen from the front by one vehicle and from the
// back by another. Only the two faces are seen, 0.75 m apart.
TEST(MapCreatorTest, BoxSeenFromBothSidesOfTheRackIsOneObject) {
  for (const double min_depth_m : {0.5, 0.0}) {
    MapCreatorOptions options;
    options.min_object_depth_m = min_depth_m;
    options.merge_opposite_faces = false;
    MapCreator map(options);
    Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.75, 0.6, 0.4)});
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    if (min_depth_m > 0.0) {
      ASSERT_EQ(map.certain_count(), 1) << "min_object_depth_m " << min_depth_m;
      EXPECT_THAT(map.objects()[0].vehicle_ids, ElementsAre("agv1", "agv2"));
      // Both faces are in the merged points: the cuboid spans the box's whole depth.
      EXPECT_NEAR(map.objects()[0].cuboid.size_m.x(), 0.75, kCuboidToleranceM);
      EXPECT_NEAR(map.objects()[0].cuboid.center_m.x(), 3.0, kCuboidToleranceM);
    } else {
      // With only min_object_size_m (0.3) the two face cuboids do not meet: the double count this option
      // exists to prevent.
      EXPECT_EQ(map.certain_count(), 2);
    }
  }
}

// A box 0.95 m deep, deeper than min_object_depth_m covers, seen on its two faces from the two aisles: the
// overlap test cannot join the two face cuboids; the opposite-face rule does.
TEST(MapCreatorTest, DeepBoxSeenFromBothSidesIsOneObjectByItsOppositeFaces) {
  for (const bool merge_opposite_faces : {true, false}) {
    MapCreatorOptions options;
    options.merge_opposite_faces = merge_opposite_faces;
    MapCreator map(options);
    Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.95, 0.6, 0.4)});
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    const MapUpdate update = feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    if (!merge_opposite_faces) {
      EXPECT_EQ(map.certain_count(), 2);
      continue;
    }
    EXPECT_EQ(update.tracks[0].decision, TrackDecision::kMerged);
    ASSERT_EQ(map.certain_count(), 1);
    EXPECT_NEAR(map.objects()[0].cuboid.size_m.x(), 0.95, kCuboidToleranceM);
    EXPECT_NEAR(map.objects()[0].cuboid.center_m.x(), 3.0, kCuboidToleranceM);
  }
}

// The same deep box, its far face seen past something that hides two thirds of it (y < 0.1 m of its -0.3 to
// 0.3 m): the two faces' extents across the normal have an intersection over union of a third, and only the
// overlap over the shorter one, opposite_face_partial_views, takes them for the two sides of one box. A face
// cut in height as well (its top hidden) is not such a view, and stays apart.
TEST(MapCreatorTest, OppositeFaceSeenInPartIsJoinedByItsOverlapOverTheShorterFace) {
  const Cuboid deep_box = Box(3.0, 0.0, 0.5, 0.95, 0.6, 0.4);
  // Between the box's +x face (x = 3.475) and the camera at x = 4.5: rays to the face at y < 0.1 pass x = 4.0 at
  // y < 0.049 ...
  const Cuboid occluder = Box(4.0, -0.225, 0.5, 0.1, 0.55, 1.0);
  // ... and, from the camera 0.6 m up, rays to the face above z = 0.56 pass x = 4.0 above z = 0.58: its top
  // 0.14 m hidden, more than opposite_face_top_tolerance_m.
  const Cuboid top_board = Box(4.0, 0.0, 0.79, 0.1, 2.0, 0.42);
  struct Case {
    bool partial_views;
    bool top_hidden;
    int counted;
  };
  for (const Case& c : {Case{true, false, 1}, Case{false, false, 2}, Case{true, true, 2}}) {
    MapCreatorOptions options;
    options.opposite_face_partial_views = c.partial_views;
    MapCreator map(options);
    Feeder feeder(&map, c.top_hidden ? std::vector<Cuboid>{deep_box, occluder, top_board}
                                     : std::vector<Cuboid>{deep_box, occluder});
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    const MapUpdate update = feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    ASSERT_EQ(update.tracks.size(), 1u);
    const std::string label = absl::StrCat("partial_views ", c.partial_views, ", top hidden ", c.top_hidden);
    EXPECT_EQ(map.certain_count(), c.counted) << label;
    if (c.counted == 1) {
      EXPECT_EQ(update.tracks[0].decision, TrackDecision::kMerged) << label;
      EXPECT_NEAR(map.objects()[0].cuboid.size_m.x(), 0.95, kCuboidToleranceM) << label;
    }
  }
}

// The 0.95 m deep box at x = 3 of the join tests, counted as objects 1 (agv1) and 2 (agv2) and seen a third
// time: `update` folded object 2 into object 1 for `reason`, and object 1 holds the whole box.
void ExpectTheDeepBoxJoinedIntoTheOlder(const MapCreator& map, const MapUpdate& update, RemovalReason reason) {
  ASSERT_EQ(map.certain_count(), 1);
  const MapObject& joined = map.objects()[0];
  EXPECT_EQ(joined.id, 1);
  EXPECT_EQ(joined.observations, 3);
  EXPECT_THAT(joined.vehicle_ids, ElementsAre("agv1", "agv2"));
  EXPECT_NEAR(joined.cuboid.size_m.x(), 0.95, kCuboidToleranceM);
  EXPECT_NEAR(joined.cuboid.center_m.x(), 3.0, kCuboidToleranceM);
  ASSERT_EQ(update.removed.size(), 1u);
  EXPECT_EQ(update.removed[0].id, 2);
  EXPECT_EQ(update.removed[0].reason, reason);
  EXPECT_THAT(update.updated_ids, ElementsAre(1));
  ASSERT_EQ(update.tracks.size(), 1u);
  EXPECT_EQ(update.tracks[0].object_id, 1);
}

// The deep box seen on its two end faces, with the opposite-face rule off: two objects, whose cuboids overlap
// too little for the detection test. Seen from the side, the side face's detection merges into one of them,
// which then spans the box's depth and overlaps the other: the two are folded into the older.
TEST(MapCreatorTest, CountedObjectsThatComeToOverlapAreJoined) {
  for (const bool join_overlapping_objects : {true, false}) {
    MapCreatorOptions options;
    options.merge_opposite_faces = false;
    options.join_overlapping_objects = join_overlapping_objects;
    MapCreator map(options);
    Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.95, 0.6, 0.4)});
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    ASSERT_EQ(map.certain_count(), 2) << "the two end faces must not pass the detection test";
    const MapUpdate update = feeder.See("agv1", CameraAt(3.0, -2.0, M_PI / 2.0), {0}, {2}, 0.9f);
    ASSERT_EQ(update.tracks.size(), 1u);
    EXPECT_EQ(update.tracks[0].decision, TrackDecision::kMerged) << update.tracks[0].detail;
    if (!join_overlapping_objects) {
      EXPECT_EQ(map.certain_count(), 2);
      continue;
    }
    ExpectTheDeepBoxJoinedIntoTheOlder(map, update, RemovalReason::kJoinedOverlapping);
    // The folded object's track now belongs to the joined one.
    EXPECT_EQ(feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f).tracks[0].object_id, 1);
    EXPECT_EQ(map.certain_count(), 1);
  }
}

// The deep box again, but a board hides most of its first face from the first camera: the two faces seen
// first cover too different rectangles to be joined, so the far face becomes a second object. Seen again
// from a pose the board does not block, the first face grows into the far face's rectangle, and the two
// objects are joined into the older one. The faces are compared by their intersection over union here: with
// opposite_face_partial_views a face seen in part within the other is joined at once (the test above), and
// the join between map objects is left for faces whose first views do not overlap enough at all.
TEST(MapCreatorTest, FaceThatGrowsIntoTheOppositeFaceOfAnotherObjectIsJoinedToIt) {
  for (const bool merge_opposite_faces : {true, false}) {
    MapCreatorOptions options;
    options.merge_opposite_faces = merge_opposite_faces;
    options.opposite_face_partial_views = false;
    MapCreator map(options);
    const Cuboid board = Box(2.0, -0.1675, 0.5, 0.02, 0.365, 1.0);  // hides y < 0.03 of the near face from (1.5, 0)
    Feeder feeder(&map, {Box(3.0, 0.0, 0.5, 0.95, 0.6, 0.4), board});
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    ASSERT_EQ(map.certain_count(), 2) << "the faces seen first must be too different for the detection rule";
    const MapUpdate update = feeder.See("agv1", CameraAt(0.5, 0.29), {0}, {1}, 0.9f);  // sees y > -0.08
    if (!merge_opposite_faces) {
      EXPECT_EQ(map.certain_count(), 2);
      continue;
    }
    ExpectTheDeepBoxJoinedIntoTheOlder(map, update, RemovalReason::kJoinedOppositeFace);
    // The far face's track now belongs to the joined object: seeing it again merges there.
    const MapUpdate again = feeder.See("agv2", CameraAt(4.5, 0.0, M_PI), {0}, {1}, 0.9f);
    EXPECT_EQ(again.tracks[0].object_id, 1);
    EXPECT_EQ(map.certain_count(), 1);
  }
}

// Two tracks of one frame on the same face: the first still sees it in part (behind the board) and merges into
// the near-face object, the second sees it whole, and its merge joins that object to the far face's. Both
// tracks' results then name the object that holds them. Intersection over union, as in the test above.
TEST(MapCreatorTest, TracksOfAFrameNameTheObjectTheirFaceWasJoinedInto) {
  MapCreatorOptions options;
  options.opposite_face_partial_views = false;
  MapCreator map(options);
  const Cuboid box = Box(3.0, 0.0, 0.5, 0.95, 0.6, 0.4);
  const Cuboid board = Box(2.0, -0.1675, 0.5, 0.02, 0.365, 1.0);
  const SyntheticCamera camera;
  std::mt19937 rng(kSeed);
  const auto see = [&](const Rigid3& pose, int64_t stamp_ns, const std::vector<std::pair<int64_t, bool>>& tracks) {
    FrameObservation frame = MakeFrame("agv1", stamp_ns, pose, camera);
    for (const auto& [track_id, behind_board] : tracks) {
      const std::vector<Cuboid> scene = behind_board ? std::vector<Cuboid>{box, board} : std::vector<Cuboid>{box};
      auto track = ObserveBox(scene, 0, pose, camera, track_id, 0.9f, kPointsPerTrack, kNoiseM, &rng);
      EXPECT_TRUE(track.has_value());
      if (track) frame.tracks.push_back(std::move(*track));
    }
    absl::StatusOr<MapUpdate> update = map.Update(frame);
    EXPECT_TRUE(update.ok()) << update.status();
    return update.ok() ? *update : MapUpdate{};
  };
  see(CameraAt(4.5, 0.0, M_PI), 1, {{1, false}});  // the far face: object 1
  see(CameraAt(1.5, 0.0), 2, {{2, true}});         // the near face in part: object 2
  ASSERT_EQ(map.certain_count(), 2);
  const MapUpdate update = see(CameraAt(1.5, 0.0), 3, {{2, true}, {3, false}});
  ASSERT_EQ(map.certain_count(), 1);
  ASSERT_EQ(update.tracks.size(), 2u);
  EXPECT_EQ(update.tracks[0].object_id, 1) << "merged into object 2, which the second track's join folded into 1";
  EXPECT_EQ(update.tracks[1].object_id, 1);
  ASSERT_EQ(update.removed.size(), 1u);
  EXPECT_EQ(update.removed[0].reason, RemovalReason::kJoinedOppositeFace);
}

// Two boxes side by side, 5 cm apart, seen only from their outer ends: the faces seen are 0.85 m apart, but
// one box is 0.5 m tall and the other 0.2 m, so they do not cover the same rectangle and stay two boxes.
TEST(MapCreatorTest, OuterFacesOfTwoNeighbouringBoxesOfDifferentHeightsAreNotJoined) {
  for (const bool merge_opposite_faces : {true, false}) {
    MapCreatorOptions options;
    options.merge_opposite_faces = merge_opposite_faces;
    MapCreator map(options);
    Feeder feeder(&map, {Box(3.0, 0.0, 0.25, 0.4, 0.6, 0.5), Box(3.45, 0.0, 0.1, 0.4, 0.6, 0.2)});
    feeder.See("agv1", CameraAt(1.0, 0.0, 0.0, 0.3), {0}, {1}, 0.9f);
    feeder.See("agv2", CameraAt(5.5, 0.0, M_PI, 0.3), {1}, {1}, 0.9f);
    EXPECT_EQ(map.certain_count(), 2) << "merge_opposite_faces " << merge_opposite_faces;
  }
}

// The scene of the top-sliver tests: a 1 m tall, 0.9 m deep box (x 2.55..3.45) and a 0.7 m box in front of
// its east face (x 3.55..3.95). From the east camera at 0.9 m only the top 0.31 m of the tall box's east face
// shows over the short box, and that strip's cuboid overlaps a cuboid of the west face too little for the
// detection test, the volume join or the opposite-face rule.
std::vector<Cuboid> TallBoxBehindAShortOne() {
  return {Box(3.0, 0.0, 0.5, 0.9, 0.6, 1.0), Box(3.75, 0.0, 0.35, 0.4, 0.6, 0.7)};
}
MapUpdate SeeOverTheShortBox(Feeder* feeder) {
  return feeder->See("agv2", CameraAt(5.5, 0.0, M_PI, 0.9), {0, 1}, {1, 2}, 0.9f);
}
double TopM(const MapObject& object) { return object.cuboid.center_m.z() + 0.5 * object.cuboid.size_m.z(); }

// Seen whole from the west first: the strip's top is the tall box's top, so it goes into that object; the
// short box, whose own top is lower, stays a box of its own.
TEST(MapCreatorTest, TopOfAFaceSeenOverAShorterBoxIsJoinedToTheBoxItTops) {
  for (const bool join_top_slivers : {true, false}) {
    MapCreatorOptions options;
    options.join_top_slivers = join_top_slivers;
    MapCreator map(options);
    Feeder feeder(&map, TallBoxBehindAShortOne());
    feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
    const MapUpdate east = SeeOverTheShortBox(&feeder);
    ASSERT_EQ(east.tracks.size(), 2u);
    const MapObject* strip = map.FindObject(east.tracks[0].object_id);
    const MapObject* in_front = map.FindObject(east.tracks[1].object_id);
    ASSERT_NE(strip, nullptr) << east.tracks[0].detail;
    ASSERT_NE(in_front, nullptr) << east.tracks[1].detail;
    EXPECT_NEAR(TopM(*in_front), 0.7, kCuboidToleranceM);
    EXPECT_NE(in_front->id, strip->id);
    if (!join_top_slivers) {
      EXPECT_EQ(map.certain_count(), 3);
      EXPECT_NEAR(TopM(*strip), 1.0, kCuboidToleranceM);
      EXPECT_LT(strip->cuboid.size_m.z(), 0.5) << "the east camera must see only the top of the tall box";
      continue;
    }
    EXPECT_EQ(map.certain_count(), 2);
    EXPECT_EQ(strip->id, 1);
    EXPECT_NEAR(strip->cuboid.size_m.x(), 0.9, kCuboidToleranceM);
    EXPECT_NEAR(strip->cuboid.center_m.x(), 3.0, kCuboidToleranceM);
    EXPECT_NEAR(strip->cuboid.size_m.z(), 1.0, kCuboidToleranceM);
  }
}

// The strip is counted first (object 1), then the west face is seen low and close, only up to 0.63 m (its top
// is not the strip's: object 3), then whole: object 3 grows to the tall box's top and is folded into the
// strip's older id.
TEST(MapCreatorTest, FaceThatGrowsToTheTopOfAStripCountedEarlierIsJoinedToIt) {
  MapCreator map(MapCreatorOptions{});
  Feeder feeder(&map, TallBoxBehindAShortOne());
  SeeOverTheShortBox(&feeder);
  ASSERT_EQ(map.certain_count(), 2);
  const MapUpdate low = feeder.See("agv1", CameraAt(2.0, 0.0, 0.0, 0.3), {0}, {1}, 0.9f);
  ASSERT_EQ(map.certain_count(), 3) << low.tracks[0].detail;
  ASSERT_EQ(low.tracks[0].object_id, 3);
  const MapUpdate whole = feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
  EXPECT_EQ(map.certain_count(), 2);
  ASSERT_EQ(whole.removed.size(), 1u);
  EXPECT_EQ(whole.removed[0].id, 3);
  EXPECT_EQ(whole.removed[0].reason, RemovalReason::kJoinedTopSliver);
  EXPECT_EQ(whole.tracks[0].object_id, 1);
  const MapObject* tall = map.FindObject(1);
  ASSERT_NE(tall, nullptr);
  EXPECT_NEAR(tall->cuboid.size_m.x(), 0.9, kCuboidToleranceM);
  EXPECT_NEAR(tall->cuboid.size_m.z(), 1.0, kCuboidToleranceM);
}

// Tracks are filtered on several threads and merged in input order, so the map and every track's result
// are the same, to the last bit, whatever the number of threads.
TEST(MapCreatorTest, TheMapDoesNotDependOnTheNumberOfFilterThreads) {
  std::vector<Cuboid> row;
  for (int i = 0; i < 6; ++i) row.push_back(Box(3.0, -1.5 + 0.6 * i, 0.25 + 0.05 * i, 0.4, 0.5, 0.5 + 0.05 * i));
  const auto run = [&row](int filter_threads, std::vector<MapUpdate>* updates) {
    MapCreatorOptions options;
    options.filter_threads = filter_threads;
    MapCreator map(options);
    Feeder feeder(&map, row);
    for (const double y : {-0.4, 0.0, 0.4}) {
      updates->push_back(feeder.See("agv1", CameraAt(0.8, y), {0, 1, 2, 3, 4, 5}, {1, 2, 3, 4, 5, 6}, 0.9f));
    }
    return map.objects();
  };
  std::vector<MapUpdate> one_thread;
  std::vector<MapUpdate> four_threads;
  const std::vector<MapObject> with_one = run(1, &one_thread);
  const std::vector<MapObject> with_four = run(4, &four_threads);
  ASSERT_EQ(with_one.size(), with_four.size());
  EXPECT_GE(with_one.size(), 4u);
  for (size_t i = 0; i < with_one.size(); ++i) {
    EXPECT_EQ(with_one[i].id, with_four[i].id);
    EXPECT_EQ(with_one[i].observations, with_four[i].observations);
    EXPECT_EQ(with_one[i].cuboid.center_m, with_four[i].cuboid.center_m);
    EXPECT_EQ(with_one[i].cuboid.size_m, with_four[i].cuboid.size_m);
    EXPECT_EQ(with_one[i].points_world, with_four[i].points_world);
  }
  ASSERT_EQ(one_thread.size(), four_threads.size());
  for (size_t u = 0; u < one_thread.size(); ++u) {
    ASSERT_EQ(one_thread[u].tracks.size(), four_threads[u].tracks.size());
    for (size_t t = 0; t < one_thread[u].tracks.size(); ++t) {
      EXPECT_EQ(one_thread[u].tracks[t].decision, four_threads[u].tracks[t].decision);
      EXPECT_EQ(one_thread[u].tracks[t].object_id, four_threads[u].tracks[t].object_id);
      EXPECT_EQ(one_thread[u].tracks[t].inliers, four_threads[u].tracks[t].inliers);
      EXPECT_EQ(one_thread[u].tracks[t].detail, four_threads[u].tracks[t].detail);
    }
  }
}

TEST(MapCreatorTest, LowConfidenceDetectionIsUncertainAndDeletedWhenItsTrackBecomesCertain) {
  MapCreatorOptions options;
  options.detection_threshold = 0.5;
  MapCreator map(options);
  Feeder feeder(&map, {Box(4.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  MapUpdate update = feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {9}, 0.3f);
  ASSERT_THAT(update.added_ids, ElementsAre(-1));
  EXPECT_TRUE(update.tracks[0].uncertain_in_detection);
  EXPECT_EQ(update.tracks[0].position_issues, 0u);
  feeder.See("agv1", CameraAt(1.6, 0.0), {0}, {9}, 0.35f);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].id, -1);
  EXPECT_EQ(map.objects()[0].kind, UncertaintyKind::kDetection);
  EXPECT_EQ(map.objects()[0].observations, 2);
  EXPECT_EQ(map.certain_count(), 0);

  update = feeder.See("agv1", CameraAt(1.7, 0.0), {0}, {9}, 0.8f);
  EXPECT_THAT(update.added_ids, ElementsAre(1));
  ASSERT_EQ(update.removed.size(), 1u);
  EXPECT_EQ(update.removed[0].id, -1);
  EXPECT_EQ(update.removed[0].reason, RemovalReason::kBecameCertain);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_EQ(map.objects()[0].id, 1);
  // Later uncertain detections of the counted track are not turned into uncertain areas again.
  update = feeder.See("agv1", CameraAt(1.8, 0.0), {0}, {9}, 0.2f);
  EXPECT_EQ(update.tracks[0].skip_reason, SkipReason::kTrackAlreadyCertain);
  EXPECT_EQ(map.uncertain_count(), 0);
}

TEST(MapCreatorTest, UncertainAreaIsDeletedWhenACertainDetectionOfAnotherTrackIsAddedNearby) {
  MapCreator map(MapCreatorOptions{});
  Feeder feeder(&map, {Box(4.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {2}, 0.3f);
  ASSERT_EQ(map.uncertain_count(), 1);
  // The tracker lost the box; a new track sees it certainly.
  const MapUpdate update = feeder.See("agv1", CameraAt(1.6, 0.1), {0}, {3}, 0.9f);
  ASSERT_EQ(update.removed.size(), 1u);
  EXPECT_EQ(update.removed[0].reason, RemovalReason::kNearCertain);
  EXPECT_EQ(map.certain_count(), 1);
  EXPECT_EQ(map.uncertain_count(), 0);
}

TEST(MapCreatorTest, UncertainAreaIsDiscardedWhenTheVehicleGetsCloseAndItStaysUncertain) {
  MapCreatorOptions options;
  options.close_discard_distance_m = 1.5;
  MapCreator map(options);
  Feeder feeder(&map, {Box(4.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {2}, 0.3f);
  ASSERT_EQ(map.uncertain_count(), 1);
  // Close, but looking away: the area stays.
  MapUpdate update = feeder.Pass("agv1", CameraAt(3.0, 0.0, M_PI));
  EXPECT_TRUE(update.removed.empty());
  EXPECT_EQ(map.uncertain_count(), 1);
  // Close and looking at it, still a low confidence: a false positive, discarded.
  update = feeder.See("agv1", CameraAt(2.9, 0.0), {0}, {2}, 0.3f);
  ASSERT_EQ(update.removed.size(), 1u);
  EXPECT_EQ(update.removed[0].id, -1);
  EXPECT_EQ(update.removed[0].reason, RemovalReason::kDiscardedClose);
  EXPECT_TRUE(map.objects().empty());
}

TEST(MapCreatorTest, PlaneSeenFromAboveFailsTheVerticalTest) {
  MapCreator map(MapCreatorOptions{});
  SyntheticCamera camera;
  // A flat, 2 cm high slab on the floor 3 m ahead of a camera at 1 m: mostly its top is seen.
  const std::vector<Cuboid> boxes = {Box(3.0, 0.0, 0.01, 0.8, 0.8, 0.02)};
  const Rigid3 pose = CameraAt(0.0, 0.0, 0.0, 1.0);
  std::mt19937 rng(kSeed);
  FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
  auto track = ObserveBox(boxes, 0, pose, camera, 1, 0.95f, kPointsPerTrack, kNoiseM, &rng);
  ASSERT_TRUE(track.has_value());
  frame.tracks.push_back(*track);
  const absl::StatusOr<MapUpdate> update = map.Update(frame);
  ASSERT_TRUE(update.ok()) << update.status();
  EXPECT_EQ(update->tracks[0].decision, TrackDecision::kSkipped);
  EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kPlaneNotVertical) << update->tracks[0].detail;
  EXPECT_TRUE(map.objects().empty());
}

TEST(MapCreatorTest, DetectionAtTheImageSideIsUncertainInPosition) {
  MapCreator map(MapCreatorOptions{});
  Feeder feeder(&map, {Box(4.0, 0.0, 0.5, 0.5, 0.6, 0.4)});
  // Yawed so that the box lands on the right border of the image.
  const Rigid3 pose = CameraAt(1.5, 0.0, 0.62);
  const MapUpdate update = feeder.See("agv1", pose, {0}, {4}, 0.9f);
  ASSERT_EQ(update.tracks.size(), 1u);
  ASSERT_EQ(update.tracks[0].skip_reason, SkipReason::kNone) << update.tracks[0].detail;
  EXPECT_FALSE(update.tracks[0].uncertain_in_detection);
  EXPECT_TRUE(update.tracks[0].position_issues & kAtImageSide);
  ASSERT_EQ(map.objects().size(), 1u);
  EXPECT_LT(map.objects()[0].id, 0);
  EXPECT_EQ(map.objects()[0].kind, UncertaintyKind::kPosition);
  EXPECT_EQ(map.objects()[0].position_uncertain_observations, 1);
}

TEST(MapCreatorTest, FarPlaneIsUncertainWithTheStrictPresetAndCountedWithTheLaxOne) {
  const std::vector<Cuboid> boxes = {Box(6.25, 0.0, 0.5, 0.5, 0.8, 0.6)};  // face 5 m from the camera
  for (const bool strict : {true, false}) {
    MapCreatorOptions options;
    options.position = strict ? HighPositionThresholds() : LowPositionThresholds();
    options.position.min_inliers = 20;
    options.position.min_inlier_fraction = 0.3;
    MapCreator map(options);
    Feeder feeder(&map, boxes);
    const MapUpdate update = feeder.See("agv1", CameraAt(1.0, 0.0), {0}, {1}, 0.9f);
    ASSERT_EQ(update.tracks[0].skip_reason, SkipReason::kNone) << update.tracks[0].detail;
    EXPECT_EQ(update.tracks[0].position_issues & kPlaneTooFar, strict ? kPlaneTooFar : 0u);
    EXPECT_EQ(map.certain_count(), strict ? 0 : 1);
  }
}

// A rack upright: 8 cm square, 1.5 m tall, standing 3 m ahead of the camera.
const Cuboid kUpright = Box(2.6, 0.0, 0.75, 0.08, 0.08, 1.5);

TEST(MapCreatorTest, RackUprightIsSkippedAsTooSmallForABoxFace) {
  MapCreator map(MapCreatorOptions{});
  SyntheticCamera camera;
  const Rigid3 pose = CameraAt(0.0, 0.0);
  std::mt19937 rng(kSeed);
  FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
  auto track = ObserveBox({kUpright}, 0, pose, camera, 1, 0.95f, kPointsPerTrack, kNoiseM, &rng);
  ASSERT_TRUE(track.has_value());
  frame.tracks.push_back(*track);
  const absl::StatusOr<MapUpdate> update = map.Update(frame);
  ASSERT_TRUE(update.ok()) << update.status();
  EXPECT_EQ(update->tracks[0].decision, TrackDecision::kSkipped);
  EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kFaceTooSmall) << update->tracks[0].detail;
  EXPECT_TRUE(map.objects().empty());
}

// A rack beam's front as the lidar sees it: the 0.12 m beam spread to 0.14 m by range noise, 1 m of it in the
// crop, 3 m ahead. It is no box face; a face of the smallest box (0.25 m) at the same place is one.
TEST(MapCreatorTest, RackBeamFrontIsSkippedAsTooLowForABoxFace) {
  for (const double height_m : {0.14, 0.25}) {
    MapCreator map(MapCreatorOptions{});
    SyntheticCamera camera;
    const Rigid3 pose = CameraAt(0.0, 0.0);
    std::mt19937 rng(kSeed);
    FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
    auto track = ObserveBox({Box(3.0, 0.0, 0.5, 0.05, 1.0, height_m)}, 0, pose, camera, 1, 0.95f, kPointsPerTrack,
                            kNoiseM, &rng);
    ASSERT_TRUE(track.has_value());
    frame.tracks.push_back(*track);
    const absl::StatusOr<MapUpdate> update = map.Update(frame);
    ASSERT_TRUE(update.ok()) << update.status();
    if (height_m < 0.2) {
      EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kFaceTooSmall) << update->tracks[0].detail;
      EXPECT_TRUE(map.objects().empty());
    } else {
      EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kNone) << update->tracks[0].detail;
      EXPECT_EQ(map.objects().size(), 1u);
    }
  }
}

// A plane 2.5 m wide (the structure behind a detection, or several boxes in a row) is no single box face.
TEST(MapCreatorTest, PlaneWiderThanAnyBoxIsSkippedAsTooLargeForABoxFace) {
  MapCreator map(MapCreatorOptions{});
  SyntheticCamera camera;
  const Rigid3 pose = CameraAt(0.0, 0.0);
  std::mt19937 rng(kSeed);
  FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
  auto track = ObserveBox({Box(3.0, 0.0, 0.5, 0.5, 2.5, 0.6)}, 0, pose, camera, 1, 0.95f, kPointsPerTrack, kNoiseM,
                          &rng);
  ASSERT_TRUE(track.has_value());
  frame.tracks.push_back(*track);
  const absl::StatusOr<MapUpdate> update = map.Update(frame);
  ASSERT_TRUE(update.ok()) << update.status();
  EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kFaceTooLarge) << update->tracks[0].detail;
  EXPECT_TRUE(map.objects().empty());
}

// The detection of a box with an upright in front of it: its points are the box face and, more of them, the
// upright. The upright's plane is fitted first, rejected as too small, and the box face behind it is used.
TEST(MapCreatorTest, UprightInFrontOfABoxIsSetAsideAndTheBoxFaceBehindItIsCounted) {
  const Cuboid box = Box(3.0, 0.2, 0.5, 0.5, 0.6, 0.4);
  const Rigid3 pose = CameraAt(0.0, 0.0);
  SyntheticCamera camera;
  std::mt19937 rng(kSeed);
  auto track = ObserveBox({box}, 0, pose, camera, 1, 0.95f, kPointsPerTrack, kNoiseM, &rng);
  auto upright = ObserveBox({kUpright}, 0, pose, camera, 2, 0.95f, 2 * kPointsPerTrack, kNoiseM, &rng);
  ASSERT_TRUE(track.has_value() && upright.has_value());
  track->points_camera.insert(track->points_camera.end(), upright->points_camera.begin(),
                              upright->points_camera.end());
  for (const int attempts : {1, 3}) {
    MapCreatorOptions options;
    options.plane_fit_attempts = attempts;
    MapCreator map(options);
    const MapUpdate update = UpdateWithOneTrack(&map, pose, camera, *track);
    ASSERT_EQ(update.tracks.size(), 1u);
    const TrackResult& result = update.tracks[0];
    if (attempts == 1) {
      EXPECT_EQ(result.skip_reason, SkipReason::kFaceTooSmall) << result.detail;
      EXPECT_TRUE(map.objects().empty());
      continue;
    }
    ASSERT_EQ(result.decision, TrackDecision::kAdded) << result.detail;
    // The points of the upright do not count against the face's inlier fraction: the box is certain.
    EXPECT_EQ(result.position_issues, 0u);
    ASSERT_EQ(map.certain_count(), 1);
    const Cuboid& cuboid = map.objects()[0].cuboid;
    EXPECT_NEAR(cuboid.center_m.y(), box.center_m.y(), kCuboidToleranceM);
    EXPECT_NEAR(cuboid.size_m.y(), box.size_m.y(), kCuboidToleranceM);
    EXPECT_NEAR(cuboid.center_m.x() - 0.5 * cuboid.size_m.x(), box.center_m.x() - 0.5 * box.size_m.x(),
                kCuboidToleranceM);  // the front face
  }
}

// A box on a shelf above the camera: its detection holds the box face (and some of its bottom) and the beam
// it stands on, in front of and below it (here 0.4 of the crop's points). The beam does not count against the
// face's inlier fraction; the same points above the face (something in front of the box's top) still do.
TEST(MapCreatorTest, WhatABoxStandsOnDoesNotCountAgainstItsInlierFraction) {
  const Cuboid box = Box(3.0, 0.0, 2.3, 0.5, 0.6, 0.4);
  const Cuboid beam_below = Box(2.55, 0.0, 1.98, 0.05, 1.0, 0.12);
  const Cuboid beam_above = Box(2.55, 0.0, 2.62, 0.05, 1.0, 0.12);
  const Rigid3 pose = LookingCameraPose(Eigen::Vector3d(0.0, 0.0, 1.6), 0.0);
  SyntheticCamera camera;
  for (const bool ignores_support : {false, true}) {
    for (const bool beam_is_below : {true, false}) {
      const Cuboid& beam = beam_is_below ? beam_below : beam_above;
      std::mt19937 rng(kSeed);
      auto track = ObserveBox({box}, 0, pose, camera, 1, 0.95f, kPointsPerTrack, kNoiseM, &rng);
      auto structure = ObserveBox({beam}, 0, pose, camera, 2, 0.95f, 2 * kPointsPerTrack / 3, kNoiseM, &rng);
      ASSERT_TRUE(track.has_value() && structure.has_value());
      track->points_camera.insert(track->points_camera.end(), structure->points_camera.begin(),
                                  structure->points_camera.end());
      MapCreatorOptions options;
      options.inlier_fraction_ignores_support = ignores_support;
      MapCreator map(options);
      const MapUpdate update = UpdateWithOneTrack(&map, pose, camera, *track);
      ASSERT_EQ(update.tracks.size(), 1u);
      const TrackResult& result = update.tracks[0];
      ASSERT_EQ(result.decision, TrackDecision::kAdded) << result.detail;
      SCOPED_TRACE(absl::StrCat("ignores_support ", ignores_support, ", beam ", beam_is_below ? "below" : "above"));
      // The box's own points (SOR drops a few of either).
      const int box_points = static_cast<int>(track->points_camera.size() - structure->points_camera.size());
      if (ignores_support && beam_is_below) {
        EXPECT_LE(result.face_candidates, box_points);
        EXPECT_EQ(result.position_issues, 0u);
        EXPECT_EQ(map.certain_count(), 1);
      } else {
        EXPECT_GT(result.face_candidates, box_points);
        EXPECT_EQ(result.position_issues, static_cast<uint32_t>(kTooFewInliers));
        EXPECT_EQ(map.certain_count(), 0);
      }
    }
  }
}

// A top-level box whose 2D box the image edge cuts holds more of the beam and pallet under it than of its
// own face, so the strip's plane wins the fit. The box rising behind the strip makes it uncertain in
// position; without the test (fraction 1) the strip is counted as a box. The strip alone is counted.
TEST(MapCreatorTest, FaceWithAnObjectRisingBehindItIsUncertain) {
  const Cuboid strip = Box(2.55, 0.0, 3.2, 0.05, 1.0, 0.3);
  const Cuboid box = Box(3.0, 0.0, 3.6, 0.5, 0.6, 0.5);
  const Rigid3 pose = LookingCameraPose(Eigen::Vector3d(0.0, 0.0, 2.4), 0.0);
  SyntheticCamera camera;
  std::mt19937 rng(kSeed);
  auto behind = ObserveBox({box}, 0, pose, camera, 1, 0.95f, 2 * kPointsPerTrack / 3, kNoiseM, &rng);
  auto track = ObserveBox({strip}, 0, pose, camera, 1, 0.95f, 4 * kPointsPerTrack / 3, kNoiseM, &rng);
  ASSERT_TRUE(track.has_value() && behind.has_value());
  const TrackObservation strip_alone = *track;
  track->points_camera.insert(track->points_camera.end(), behind->points_camera.begin(), behind->points_camera.end());
  for (const double max_fraction : {0.1, 1.0}) {
    for (const bool with_box_behind : {true, false}) {
      SCOPED_TRACE(absl::StrCat("max_rising_behind_fraction ", max_fraction, ", box behind ", with_box_behind));
      MapCreatorOptions options;
      options.position.max_rising_behind_fraction = max_fraction;
      MapCreator map(options);
      const MapUpdate update = UpdateWithOneTrack(&map, pose, camera, with_box_behind ? *track : strip_alone);
      ASSERT_EQ(update.tracks.size(), 1u);
      const TrackResult& result = update.tracks[0];
      ASSERT_EQ(result.decision, TrackDecision::kAdded) << result.detail;
      const Cuboid& cuboid = map.objects()[0].cuboid;
      EXPECT_NEAR(cuboid.center_m.z() + 0.5 * cuboid.size_m.z(), 3.35, kCuboidToleranceM);  // the strip's face
      const bool uncertain = with_box_behind && max_fraction < 1.0;
      EXPECT_EQ((result.position_issues & kObjectBehind) != 0, uncertain);
      EXPECT_EQ(map.certain_count(), uncertain ? 0 : 1);
    }
  }
}

TEST(MapCreatorTest, TwoAdjacentBoxesWithAFiveCentimetreGapStayTwoObjects) {
  MapCreator map(MapCreatorOptions{});
  // 0.5 wide faces at y = -0.275 and y = +0.275: a 5 cm gap.
  Feeder feeder(&map, {Box(3.0, -0.275, 0.5, 0.5, 0.5, 0.4), Box(3.0, 0.275, 0.5, 0.5, 0.5, 0.4)});
  for (int frame = 0; frame < 5; ++frame) {
    feeder.See("agv1", CameraAt(1.0 + 0.1 * frame, -0.2 + 0.1 * frame), {0, 1}, {1, 2}, 0.9f);
  }
  ASSERT_EQ(map.certain_count(), 2);
  // An id switch of the tracker (each id now on the other box) must not merge the two boxes.
  const MapUpdate update = feeder.See("agv1", CameraAt(1.6, 0.0), {0, 1}, {2, 1}, 0.9f);
  EXPECT_EQ(update.tracks[0].decision, TrackDecision::kMerged);
  EXPECT_EQ(update.tracks[1].decision, TrackDecision::kMerged);
  EXPECT_NE(update.tracks[0].object_id, update.tracks[1].object_id);
  ASSERT_EQ(map.certain_count(), 2);
  for (const MapObject& object : map.objects()) {
    EXPECT_NEAR(std::abs(object.cuboid.center_m.y()), 0.275, kCuboidToleranceM);
    EXPECT_NEAR(object.cuboid.size_m.y(), 0.5, kCuboidToleranceM);
  }
  EXPECT_NEAR(CuboidOverlapVolume(map.objects()[0].cuboid, map.objects()[1].cuboid), 0.0, 1e-9);
}

TEST(MapCreatorTest, EmptyAndNaNPointListsAreSkippedWithAReason) {
  MapCreator map(MapCreatorOptions{});
  SyntheticCamera camera;
  const std::vector<Cuboid> boxes = {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4)};
  const Rigid3 pose = CameraAt(1.5, 0.0);
  std::mt19937 rng(kSeed);
  auto good = ObserveBox(boxes, 0, pose, camera, 4, 0.9f, kPointsPerTrack, kNoiseM, &rng);
  ASSERT_TRUE(good.has_value());
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

  FrameObservation frame = MakeFrame("agv1", 1, pose, camera);
  TrackObservation empty = *good;
  empty.track_id = 1;
  empty.points_camera.clear();
  TrackObservation all_nan = *good;
  all_nan.track_id = 2;
  for (Eigen::Vector3f& point : all_nan.points_camera) point.x() = kNaN;
  TrackObservation bad_box = *good;
  bad_box.track_id = 3;
  bad_box.x_max = bad_box.x_min - 1.0f;
  TrackObservation some_nan = *good;  // a few NaN points among good ones: used
  for (size_t i = 0; i < some_nan.points_camera.size(); i += 10) some_nan.points_camera[i].z() = kNaN;
  frame.tracks = {empty, all_nan, bad_box, some_nan};

  const absl::StatusOr<MapUpdate> update = map.Update(frame);
  ASSERT_TRUE(update.ok()) << update.status();
  ASSERT_EQ(update->tracks.size(), 4u);
  EXPECT_EQ(update->tracks[0].skip_reason, SkipReason::kTooFewPoints);
  EXPECT_EQ(update->tracks[1].skip_reason, SkipReason::kTooFewPoints);
  EXPECT_FALSE(update->tracks[1].detail.empty());
  EXPECT_EQ(update->tracks[2].skip_reason, SkipReason::kInvalidTrack);
  EXPECT_EQ(update->tracks[3].decision, TrackDecision::kAdded) << update->tracks[3].detail;
  EXPECT_EQ(map.certain_count(), 1);
}

TEST(MapCreatorTest, BadFramesAreRejectedAndLeaveTheMapUnchanged) {
  MapCreator map(MapCreatorOptions{});
  SyntheticCamera camera;
  FrameObservation frame = MakeFrame("agv1", 1, CameraAt(0.0, 0.0), camera);
  frame.vehicle_id.clear();
  EXPECT_EQ(map.Update(frame).status().code(), absl::StatusCode::kInvalidArgument);
  frame = MakeFrame("agv1", 1, CameraAt(0.0, 0.0), camera);
  frame.world_from_camera.matrix()(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(map.Update(frame).status().code(), absl::StatusCode::kInvalidArgument);
  frame = MakeFrame("agv1", 1, CameraAt(0.0, 0.0), camera);
  frame.world_from_vehicle.linear() *= 2.0;  // not rigid
  EXPECT_EQ(map.Update(frame).status().code(), absl::StatusCode::kInvalidArgument);
  frame = MakeFrame("agv1", 1, CameraAt(0.0, 0.0), camera);
  frame.image_width = 0;
  EXPECT_EQ(map.Update(frame).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(map.objects().empty());
}

TEST(MapCreatorTest, InvalidOptionsAreRefusedNamingTheField) {
  MapCreatorOptions options;
  options.overlap_threshold = 1.5;
  const auto created = MapCreator::Create(options);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(created.status().message()), ::testing::HasSubstr("overlap_threshold"));
  MapCreator map(options);
  EXPECT_EQ(map.Update(MakeFrame("agv1", 1, CameraAt(0.0, 0.0), SyntheticCamera{})).status().code(),
            absl::StatusCode::kInvalidArgument);
  for (const auto& [field, set] : std::vector<std::pair<std::string, void (*)(MapCreatorOptions*)>>{
           {"min_face_size_m", [](MapCreatorOptions* o) { o->min_face_size_m = 0.0; }},
           {"plane_fit_attempts", [](MapCreatorOptions* o) { o->plane_fit_attempts = 0; }},
           {"max_face_size_m", [](MapCreatorOptions* o) { o->max_face_size_m = 0.1; }},
           {"opposite_face_min_iou", [](MapCreatorOptions* o) { o->opposite_face_min_iou = 0.0; }},
           {"join_overlap_threshold", [](MapCreatorOptions* o) { o->join_overlap_threshold = 0.0; }},
           {"filter_threads", [](MapCreatorOptions* o) { o->filter_threads = 0; }},
           {"opposite_face_top_tolerance_m",
            [](MapCreatorOptions* o) { o->opposite_face_top_tolerance_m = std::nan(""); }},
           {"sliver_top_tolerance_m", [](MapCreatorOptions* o) { o->sliver_top_tolerance_m = -0.01; }},
           {"support_margin_m", [](MapCreatorOptions* o) { o->support_margin_m = -0.01; }},
           {"position.max_rising_behind_fraction",
            [](MapCreatorOptions* o) { o->position.max_rising_behind_fraction = 1.5; }},
           {"sliver_max_height_fraction", [](MapCreatorOptions* o) { o->sliver_max_height_fraction = 1.5; }},
           {"sliver_min_across_overlap",
            [](MapCreatorOptions* o) { o->sliver_min_across_overlap = std::nan(""); }}}) {
    MapCreatorOptions bad;
    set(&bad);
    const auto refused = MapCreator::Create(bad);
    ASSERT_FALSE(refused.ok()) << field;
    EXPECT_THAT(std::string(refused.status().message()), ::testing::HasSubstr(field));
  }
  PositionThresholds thresholds;
  EXPECT_FALSE(PositionThresholdsFromName("medium", &thresholds).ok());
  ASSERT_TRUE(PositionThresholdsFromName("low", &thresholds).ok());
  EXPECT_GT(thresholds.max_plane_distance_m, HighPositionThresholds().max_plane_distance_m);
}

TEST(MapCreatorTest, RestoredMapKeepsItsObjectsAndMergesIntoThem) {
  MapCreator first(MapCreatorOptions{});
  Feeder feeder(&first, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4), Box(3.0, 2.0, 0.5, 0.5, 0.6, 0.4)});
  feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.9f);
  ASSERT_EQ(first.certain_count(), 1);

  MapCreator restored(MapCreatorOptions{});
  ASSERT_TRUE(restored.Restore(first.objects()).ok());
  Feeder again(&restored, {Box(3.0, 0.0, 0.5, 0.5, 0.6, 0.4), Box(3.0, 2.0, 0.5, 0.5, 0.6, 0.4)});
  MapUpdate update = again.See("agv9", CameraAt(1.4, 0.1), {0}, {1}, 0.9f);
  EXPECT_THAT(update.updated_ids, ElementsAre(1));
  update = again.See("agv9", CameraAt(1.5, 2.0), {1}, {2}, 0.9f);
  EXPECT_THAT(update.added_ids, ElementsAre(2));  // ids continue after the restored ones

  std::vector<MapObject> duplicate = {first.objects()[0], first.objects()[0]};
  EXPECT_EQ(restored.Restore(duplicate).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(restored.certain_count(), 2);
}

TEST(MapCreatorTest, RestoredMapGivesNoNewObjectTheIdOfADeletedOne) {
  MapCreatorOptions options;
  options.detection_threshold = 0.5;
  MapCreator restored(options);
  // Stored before the restart: the session's items went up to 7 and its areas to -4, all since deleted.
  ASSERT_TRUE(restored.Restore({}, NextMapIds{8, 5}).ok());
  Feeder feeder(&restored, {Box(4.0, 0.0, 0.5, 0.5, 0.6, 0.4), Box(4.0, 6.0, 0.5, 0.5, 0.6, 0.4)});
  MapUpdate update = feeder.See("agv1", CameraAt(1.5, 0.0), {0}, {1}, 0.3f);  // under Td: uncertain
  EXPECT_THAT(update.added_ids, ElementsAre(-5));
  update = feeder.See("agv1", CameraAt(1.5, 6.0), {1}, {2}, 0.9f);
  EXPECT_THAT(update.added_ids, ElementsAre(8));

  EXPECT_EQ(restored.Restore({}, NextMapIds{0, 1}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(restored.certain_count(), 1);
}

TEST(CuboidOverlapVolumeTest, MeasuresIdenticalRotatedAndDisjointBoxes) {
  const Cuboid unit = Box(0.0, 0.0, 0.0, 1.0, 1.0, 1.0);
  EXPECT_NEAR(CuboidOverlapVolume(unit, unit), 1.0, 1e-9);
  // Shifted by half along x: half the volume.
  EXPECT_NEAR(CuboidOverlapVolume(unit, Box(0.5, 0.0, 0.0, 1.0, 1.0, 1.0)), 0.5, 1e-9);
  // Rotated 45 degrees about the same centre: the octagon of area 2 (sqrt 2 - 1).
  EXPECT_NEAR(CuboidOverlapVolume(unit, Box(0.0, 0.0, 0.0, 1.0, 1.0, 1.0, M_PI / 4.0)), 2.0 * (std::sqrt(2.0) - 1.0),
              1e-9);
  // Half the height overlap.
  EXPECT_NEAR(CuboidOverlapVolume(unit, Box(0.0, 0.0, 0.5, 1.0, 1.0, 1.0)), 0.5, 1e-9);
  EXPECT_NEAR(CuboidOverlapVolume(unit, Box(1.05, 0.0, 0.0, 1.0, 1.0, 1.0)), 0.0, 1e-12);
  EXPECT_EQ(CuboidOverlapVolume(unit, Box(0.0, 0.0, 1.5, 1.0, 1.0, 1.0)), 0.0);
}

}  // namespace
}  // namespace rackscan::mapping
