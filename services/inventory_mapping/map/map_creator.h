#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_H_

// The 3D map creator of the inventory paper (papers/multimodal_agv_warehouse_inventory.txt, III.E,
// Algorithm 1 lines 6-20). Per frame it takes the tracked 2D detections with the lidar points inside each
// (padded) box, turns every track into a point-cloud object, filters it (SOR, passthrough, a SAC plane that
// must be vertical in the world), marks it uncertain in detection (confidence < Td) or in position (Tp),
// moves it to the world frame, fits a cuboid extended to a minimum size away from the viewpoint, and merges
// it into the map object it overlaps most, or adds it. Certain objects have positive ids, uncertain ones
// negative ids; the two never merge.
//
// The header is free of PCL on purpose (its headers are slow); PCL is used in map_creator.cc only.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/inventory_mapping/map/map_creator_options.h"

namespace rackscan::mapping {

// One tracked 2D detection in one frame.
struct TrackObservation {
  // From the tracker (>= 1); detections without tracking (Tt = 0) get fresh ids from the service. Ids are
  // per vehicle: the map keys them by (vehicle_id, track_id).
  int64_t track_id = 0;
  // Detector confidence, 0..1.
  float confidence = 0.0f;
  // The 2D box in image pixels (x right, y down), x_min < x_max, y_min < y_max.
  float x_min = 0.0f, y_min = 0.0f, x_max = 0.0f, y_max = 0.0f;
  // Lidar points inside the padded box, camera frame (OpenCV: x right, y down, z forward), metres.
  // Non-finite points are dropped and counted.
  std::vector<Eigen::Vector3f> points_camera;
};

// Everything the map creator needs of one camera frame of one vehicle.
struct FrameObservation {
  std::string vehicle_id;                          // non-empty; names the vehicle across the fleet
  int64_t stamp_ns = 0;                            // capture time, nanoseconds (any epoch, the service's choice)
  Rigid3 world_from_camera = Rigid3::Identity();   // camera (OpenCV) -> world (z up)
  Rigid3 world_from_vehicle = Rigid3::Identity();  // vehicle (x forward) -> world
  int image_width = 0;                             // pixels, > 0
  int image_height = 0;                            // pixels, > 0
  std::vector<TrackObservation> tracks;
};

enum class UncertaintyKind {
  kCertain = 0,
  // Every detection merged into the object had a confidence below Td (its max confidence is below Td).
  kDetection = 1,
  // Confidence reached Td at least once, but every such detection was uncertain in position.
  kPosition = 2,
};

const char* UncertaintyKindName(UncertaintyKind kind);

// A (vehicle, track id) pair: tracker ids are unique per vehicle only.
struct TrackKey {
  std::string vehicle_id;
  int64_t track_id = 0;
  bool operator==(const TrackKey& other) const { return track_id == other.track_id && vehicle_id == other.vehicle_id; }
  bool operator<(const TrackKey& other) const {
    return vehicle_id != other.vehicle_id ? vehicle_id < other.vehicle_id : track_id < other.track_id;
  }
};

// A counted box (id > 0) or an uncertain area (id < 0) of the map. Ids are never reused within one
// MapCreator; they are the map's own, not the tracker's.
struct MapObject {
  int64_t id = 0;
  UncertaintyKind kind = UncertaintyKind::kCertain;
  // Max of the detector confidences merged (0..1).
  double confidence = 0.0;
  // Voxelized (MapCreatorOptions::voxel_size_m) inlier points of the box faces seen, world frame, metres.
  std::vector<Eigen::Vector3f> points_world;
  // The box fitted to points_world in the floor plane (yaw about +z), each dimension at least
  // min_object_size_m, extended away from the viewpoint of the last merge.
  Cuboid cuboid;
  // Detections merged into the object (1 when added), and how many of them were uncertain in detection and
  // in position (a detection can be both).
  int64_t observations = 0;
  int64_t detection_uncertain_observations = 0;
  int64_t position_uncertain_observations = 0;
  int64_t first_stamp_ns = 0;
  int64_t last_stamp_ns = 0;
  // Sorted, unique: the vehicles whose detections were merged into the object.
  std::vector<std::string> vehicle_ids;
  // Sorted, unique: the (vehicle, track) pairs merged into the object.
  std::vector<TrackKey> tracks;
  // Weighted sum of (cos 4a, sin 4a) over the face normal yaws a of the merged detections; the cuboid yaw is
  // its angle / 4 (box faces are at right angles, so normals vote modulo 90 degrees). Kept so that a
  // restored object keeps its orientation.
  Eigen::Vector2d yaw_votes = Eigen::Vector2d::Zero();

  bool certain() const { return id > 0; }
};

// What happened to one track of a frame.
enum class TrackDecision {
  kAdded = 0,    // a new map object was created from it
  kMerged = 1,   // it was merged into an existing map object
  kSkipped = 2,  // it was not used; see SkipReason
};

enum class SkipReason {
  kNone = 0,
  kInvalidTrack = 1,         // bad id, confidence or box
  kTooFewPoints = 2,         // fewer than min_points finite points (empty lists and all-NaN lists too)
  kFilteredOut = 3,          // fewer than min_points left after SOR or passthrough
  kNoPlane = 4,              // the SAC fit found no plane with at least min_points inliers
  kPlaneNotVertical = 5,     // the plane's normal is not horizontal in the world
  kTrackAlreadyCertain = 6,  // an uncertain detection of a (vehicle, track) already counted
  kCoveredByCertain = 7,     // an uncertain detection on top of a counted box
  kFaceTooSmall = 8,         // the vertical planes found are narrower or lower than min_face_size_m
  kFaceTooLarge = 9,         // ... or wider or taller than max_face_size_m
};

const char* SkipReasonName(SkipReason reason);

// Bit flags of PositionThresholds broken by a detection.
enum PositionIssue : uint32_t {
  kPlaneTooFar = 1u << 0,
  kTooFewInliers = 1u << 1,
  kNotFrontal = 1u << 2,
  kAtImageSide = 1u << 3,
  // Something rises behind the face, above its top: the face may be the front of what holds the detected
  // object (PositionThresholds::max_rising_behind_fraction).
  kObjectBehind = 1u << 4,
};

struct TrackResult {
  int64_t track_id = 0;
  TrackDecision decision = TrackDecision::kSkipped;
  SkipReason skip_reason = SkipReason::kNone;
  std::string detail;     // human-readable reason when skipped
  int64_t object_id = 0;  // the map object it went into, 0 when skipped
  bool uncertain_in_detection = false;
  uint32_t position_issues = 0;  // PositionIssue bits; non-zero means uncertain in position
  int inliers = 0;               // inliers of the face kept, or of the largest plane tried when skipped
  // What the position thresholds were applied to, for the face kept (0 when skipped): the points the face
  // was fitted to (the inlier fraction's denominator), the distance from the camera to the inliers'
  // centroid (metres), and the angle between the view ray to that centroid and the face normal (degrees).
  int face_candidates = 0;
  double plane_distance_m = 0.0;
  double view_angle_deg = 0.0;
};

enum class RemovalReason {
  kBecameCertain = 0,   // its (vehicle, track) was detected certainly
  kNearCertain = 1,     // a certain detection was added or merged next to it
  kDiscardedClose = 2,  // the vehicle came close and it stayed uncertain
  // A counted object that grew into the other face of another counted object's box (merge_opposite_faces);
  // its points and observations went into that object, which keeps the older id.
  kJoinedOppositeFace = 3,
  // A counted object whose refitted cuboid came to overlap another counted object by the overlap test
  // (join_overlapping_objects); folded the same way.
  kJoinedOverlapping = 4,
  // A counted object seen only as the top of a face, whose top is another counted object's top on the same
  // or the opposite face of one box (join_top_slivers); folded the same way.
  kJoinedTopSliver = 5,
};

const char* RemovalReasonName(RemovalReason reason);

struct RemovedObject {
  int64_t id = 0;
  RemovalReason reason = RemovalReason::kNearCertain;
};

// The net change of the map in one Update() call, so the service can persist and stream it. An object
// created and removed in the same call appears in none of the lists.
struct MapUpdate {
  std::vector<int64_t> added_ids;      // new objects, present after the call
  std::vector<int64_t> updated_ids;    // objects that existed before and were merged into, still present
  std::vector<RemovedObject> removed;  // objects that existed before the call and are gone
  std::vector<TrackResult> tracks;     // one per input track, in input order
};

// Thread-compatible: one caller at a time (the service serializes calls). A fleet of vehicles feeds one
// MapCreator; tracks are keyed by (vehicle_id, track_id), so no box is counted twice across vehicles or
// revisits as long as the detections of it overlap (see MapCreatorOptions::overlap_threshold).
// The smallest id magnitudes a map may give its next certain and its next uncertain object.
struct NextMapIds {
  int64_t certain = 1;
  int64_t uncertain = 1;
};

class MapCreator {
 public:
  // Invalid options do not fail here: every Update() then returns their INVALID_ARGUMENT. Use Create() to
  // learn it early.
  explicit MapCreator(MapCreatorOptions options);
  ~MapCreator();
  MapCreator(MapCreator&&) noexcept;
  MapCreator& operator=(MapCreator&&) noexcept;
  MapCreator(const MapCreator&) = delete;
  MapCreator& operator=(const MapCreator&) = delete;

  // INVALID_ARGUMENT naming the field for invalid options.
  static absl::StatusOr<std::unique_ptr<MapCreator>> Create(MapCreatorOptions options);

  // Runs Algorithm 1 lines 6-20 on one frame. INVALID_ARGUMENT (map unchanged) for an empty vehicle id, a
  // non-positive image size or a non-finite or non-rigid pose; a bad track only skips that track (see
  // MapUpdate::tracks).
  absl::StatusOr<MapUpdate> Update(const FrameObservation& frame);

  // Replaces the map with objects restored from storage (e.g. after a restart), keeping their ids; new ids
  // continue after the largest magnitudes, and at `next_ids` or later (the ids of objects deleted before the
  // restart are not given again). INVALID_ARGUMENT (map unchanged) for a zero or duplicate id, an id whose sign
  // does not match its kind, non-finite geometry, or a next id below 1.
  absl::Status Restore(std::vector<MapObject> objects, const NextMapIds& next_ids = {});

  // Certain and uncertain objects, in creation order. Invalidated by the next Update() or Restore().
  const std::vector<MapObject>& objects() const;
  // nullptr when there is no object with that id.
  const MapObject* FindObject(int64_t id) const;
  int64_t certain_count() const;
  int64_t uncertain_count() const;

  const MapCreatorOptions& options() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Exposed for tests and for the service's own geometry: the overlap volume of two cuboids that rotate
// about +z only (cubic metres).
double CuboidOverlapVolume(const Cuboid& a, const Cuboid& b);

}  // namespace rackscan::mapping

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_H_
