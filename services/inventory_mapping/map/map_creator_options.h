#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_OPTIONS_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_OPTIONS_H_

// Options of the 3D map creator (paper III.E, Algorithm 1). Plain structs with documented units and
// defaults; the lead maps them to typed proto options later. ValidateMapCreatorOptions() names the first
// field that is out of range.

#include <string>

#include "absl/status/status.h"

namespace rackscan::mapping {

// The position-certainty thresholds Tp (paper III.E "uncertainty in the object location"). A detection whose
// fitted plane breaks any of them is uncertain in position.
struct PositionThresholds {
  // The plane is "too far away" when the distance from the camera centre to the centroid of the plane's
  // inliers exceeds this (metres, > 0).
  double max_plane_distance_m = 5.0;
  // The plane has "a low number of inliers" when it has fewer than this many inlier points (>= 3) ...
  int min_inliers = 60;
  // ... or when its inliers are a smaller fraction than this of the points that reached the plane fit, its
  // support left out (MapCreatorOptions::inlier_fraction_ignores_support) (0..1).
  double min_inlier_fraction = 0.7;
  // The plane is "not seen frontally" when the angle between the camera's view ray to the inlier centroid
  // and the plane normal exceeds this (degrees, 0..90).
  double max_view_angle_deg = 60.0;
  // The box is "at the side of the image" when its 2D box comes closer than this to the left or right image
  // border (pixels, >= 0).
  double image_side_margin_px = 20.0;
  // The face "has an object behind it" when more than this fraction of its inlier count lie among the points
  // it was fitted among up to opposite_face_max_distance_m behind it and more than support_margin_m above its
  // top, the highest at least min_face_size_m above it (0..1; 1 = never): the beam and pallet under a top-level
  // box cut by the image's top edge, whose plane wins the fit.
  double max_rising_behind_fraction = 0.1;
};

// Table 1's "H": strict thresholds, few detections counted but precise positions. Chosen on simulator seed 7
// (small warehouse, oracle detector, the sweep route): with a forward camera driving down an aisle a rack face
// is never within 40 degrees of frontal while in view, so the first 40 degree / 40 px / 4 m preset left
// two thirds of the boxes uncertain (recall 0.36); 60 degrees / 20 px / 5 m doubled recall (0.70) at the
// same precision (0.84), together with min_object_depth_m 0.5.
PositionThresholds HighPositionThresholds();
// Table 1's "L": lax thresholds, more detections counted, positions less sure.
PositionThresholds LowPositionThresholds();

// "high" | "low" (case-sensitive) -> the preset; INVALID_ARGUMENT otherwise.
absl::Status PositionThresholdsFromName(const std::string& name, PositionThresholds* thresholds);

struct MapCreatorOptions {
  // Tt: the tracker's detection threshold (0..1). The map creator does not use it: the service passes it to
  // the tracker (0 means "no tracker": every detection gets a fresh track id). Stored here so one options
  // message carries the whole of Algorithm 1's input.
  double tracking_threshold = 0.3;
  // Td: a detection with a detector confidence below this is uncertain in detection (0..1).
  double detection_threshold = 0.5;
  // Tp: the position-certainty thresholds, default the strict preset.
  PositionThresholds position = HighPositionThresholds();

  // Input guard: tracks with fewer finite points than this, or fewer left after a filter, are skipped
  // (points, >= 3).
  int min_points = 15;

  // Statistical Outlier Removal: a point is an outlier when its mean distance to its k nearest neighbours is
  // more than stddev_multiplier standard deviations above the cloud's mean of that distance.
  int sor_mean_k = 8;                  // neighbours, >= 1
  double sor_stddev_multiplier = 1.5;  // > 0

  // Passthrough: points whose camera depth (z, OpenCV frame) is outside [min, max] are dropped (metres,
  // 0 <= min < max).
  double passthrough_min_depth_m = 0.2;
  double passthrough_max_depth_m = 8.0;

  // SAC plane fit (RANSAC, plane model): a point is an inlier within this distance of the plane (metres, > 0)
  double plane_inlier_distance_m = 0.03;
  int plane_max_iterations = 100;  // >= 1
  // The plane must be vertical in the world: the angle between its normal and the floor plane must not
  // exceed this (degrees, 0..90). A plane that fails is rejected (boxes are never seen from above).
  double max_plane_tilt_deg = 15.0;
  // A box face is at least this wide and tall (metres, > 0): the extent of the plane's inliers along the
  // horizontal in-plane axis and along the vertical, between their 5th and 95th percentiles. A narrower plane
  // is a rack upright (0.08 m) or beam (0.12 m) in front of the box, widened by a few centimetres of range
  // noise and depth inflation, not a box face (the simulator's boxes are at least 0.25 m on a side). At 0.12 m
  // the top level's beam front, seen 0.13-0.17 m tall, passed and was counted (map/README.md).
  double min_face_size_m = 0.15;
  // ... and at most this wide and tall (metres, > min_face_size_m): a wider plane cuts through several boxes or
  // the structure behind them (its inliers spread along a line through a rack), not one box face.
  double max_face_size_m = 1.5;
  // Planes tried per track: when the dominant plane is not vertical or its size is out of those bounds, its
  // inliers are removed and the next plane of the remaining points is tried (>= 1; 1 = the paper's one fit).
  int plane_fit_attempts = 3;
  // The inlier fraction (PositionThresholds::min_inlier_fraction) leaves out the points that reached the face
  // fit but lie more than support_margin_m below the face's lowest inlier: what a box stands on (the beam and
  // pallet under a box on a shelf, the floor under one on the floor) is in its 2D box whenever the camera
  // looks at it from below or from above, and is no sign that the face found is the wrong plane.
  bool inlier_fraction_ignores_support = true;
  double support_margin_m = 0.05;  // >= 0
  // Threads that filter a frame's tracks (steps 1-5, independent per track) before they are merged into the
  // map one by one in input order (>= 1; the map is the same for every value, only the time differs). More
  // than the frame's tracks are not started.
  int filter_threads = 2;

  // Edge of the cubic voxels of the merged object clouds (metres, > 0).
  double voxel_size_m = 0.03;
  // Each cuboid dimension is extended to at least this, away from the viewpoint (metres, > 0): one face of a
  // box is seen, so its depth is unknown.
  double min_object_size_m = 0.3;
  // ... and its extent along the seen face's normal (the depth into the rack) to at least this (metres,
  // >= 0; below min_object_size_m it has no effect). The same box seen from the two aisles of a rack gives two
  // faces up to the box's depth apart; their cuboids overlap by at least overlap_threshold only when this is
  // at least depth / (2 - overlap_threshold): 0.5 m covers boxes up to 0.85 m deep.
  double min_object_depth_m = 0.5;

  // Opposite faces: a certain detection that passes no overlap test is merged into the certain object that is
  // the other side of the same box, when there is one: an object seen on one face only (its points at most
  // opposite_face_max_thickness_m thick along the detection's face normal), wholly behind the detection's face
  // and at most opposite_face_max_distance_m from it, whose face covers nearly the same rectangle (the
  // product of the two faces' agreement across the normal and their intersection over union in height at least
  // opposite_face_min_iou; the agreement across is an intersection over union too, or with
  // opposite_face_partial_views the overlap over the shorter extent). A box seen from both ends of an aisle,
  // or from both aisles when it is deeper than min_object_depth_m covers, then counts once. The same test also
  // runs between map objects: a counted object still seen on one face only that grows (by a merge) into the
  // other face of another counted object's box is joined to it, the older id kept
  // (RemovalReason::kJoinedOppositeFace), since a face first seen in part can be too small for the test when
  // the other face is first seen.
  bool merge_opposite_faces = true;
  double opposite_face_max_thickness_m = 0.25;  // > 0; covers the spread of localisation along the normal
  double opposite_face_max_distance_m = 1.0;    // > 0; the largest box dimension expected
  double opposite_face_min_iou = 0.5;           // (0, 1]
  // When the two faces' tops agree within opposite_face_top_tolerance_m, the agreement across the normal is
  // the overlap over the shorter of the two extents, not their intersection over union: a box's side face is
  // seen from an aisle through the gap beside the box, only the part nearer that aisle, so of the two side
  // faces one is often seen in part and the other whole (on the simulated route, 5 of the 11 double counts of
  // seeds 167, 171 and 172 were such pairs); cut across, not in height, so it still reaches the box's top. Only
  // objects seen on one face qualify (the thickness test), so this rule never folds in a neighbour seen from
  // the front.
  bool opposite_face_partial_views = true;
  double opposite_face_top_tolerance_m = 0.1;  // >= 0

  // Overlap test: a detection is merged into the map object it overlaps most when the overlap volume is at
  // least this fraction of the smaller of the two cuboid volumes (0..1].
  double overlap_threshold = 0.3;
  // The overlap test between counted objects too: a certain object that, refitted after a merge or an add,
  // overlaps another certain object by at least join_overlap_threshold of the smaller volume is folded with
  // it into the older id (RemovalReason::kJoinedOverlapping), unless the points of the two would together
  // span more than max_face_size_m along an axis. An object's cuboid grows with its points and its
  // extension follows the latest viewpoint, so two objects of one box, each started by a detection that
  // overlapped neither, can come to overlap later; the detection test alone never compares them again. The
  // bar is higher than overlap_threshold's: two established objects that overlap a little are more often two
  // neighbouring boxes, each extended by min_object_depth_m, than one.
  bool join_overlapping_objects = true;
  double join_overlap_threshold = 0.5;  // (0, 1]
  // Top slivers: a tall box whose lower part is hidden from a viewpoint (a shorter box stands in front of it
  // along the line of sight) shows only the top of that face, and the detector boxes that strip alone. Such
  // a counted object S is folded into a counted object B (RemovalReason::kJoinedTopSliver, older id kept)
  // when all of these hold, in B's frame:
  //   - S is one face: its points are at most opposite_face_max_thickness_m thick along a floor axis (its
  //     normal axis), and its face lies on B's points along that axis or at most opposite_face_max_distance_m
  //     beyond them (the same face of the box, or the opposite one);
  //   - their tops agree within sliver_top_tolerance_m, and S's points are at most
  //     sliver_max_height_fraction of B's points' height;
  //   - along the other floor axis, B's points cover at least sliver_min_across_overlap of S's width;
  //   - the points of the two together span at most max_face_size_m along every axis.
  // A neighbour on the same shelf with its own top shares its bottom, not its top, with B; one of the same
  // height is a sliver only when it is hidden in its lower part and never seen otherwise.
  bool join_top_slivers = true;
  double sliver_top_tolerance_m = 0.05;      // >= 0
  double sliver_max_height_fraction = 0.5;   // (0, 1]
  double sliver_min_across_overlap = 0.25;   // (0, 1]
  // An object that already carries the detection's (vehicle, track id) is merged with a lower bar: this
  // fraction (0..overlap_threshold). The tracker's id is a hint, the overlap still decides; an id switch
  // onto a neighbouring box therefore does not merge two boxes.
  double same_track_overlap_threshold = 0.05;

  // When a certain detection is added or merged, uncertain objects whose cuboid centre is within this of the
  // certain cuboid's centre (metres, >= 0), or that overlap it by at least overlap_threshold, are deleted.
  double uncertain_delete_radius_m = 0.3;
  // An uncertain detection that overlaps a certain object (overlap_threshold) or lies within
  // uncertain_delete_radius_m of one is dropped instead of added: the box is already counted.
  bool suppress_uncertain_near_certain = true;

  // An uncertain object still uncertain after a frame in which the vehicle (world_from_vehicle origin) came
  // within this floor-plane distance of its cuboid centre, with the centre in front of the camera and within
  // close_discard_max_view_angle_deg of its optical axis, is discarded as a false positive (metres, >= 0;
  // 0 disables).
  double close_discard_distance_m = 1.5;
  double close_discard_max_view_angle_deg = 45.0;  // 0..90

  // The map remembers which (vehicle, track) pairs it merged into which object, for the rules above; a pair
  // whose track the vehicle has not reported for this long (its frames' stamps, seconds, > 0) is forgotten,
  // so a long session does not keep one entry per track ever seen. The tracker drops a lost track after its
  // buffer (1 s at the simulator's 10 Hz camera) and never gives its id again, so a forgotten pair is never
  // asked for.
  double track_key_retention_s = 120.0;
};

// OK, or INVALID_ARGUMENT naming the first field out of range.
absl::Status ValidateMapCreatorOptions(const MapCreatorOptions& options);

}  // namespace rackscan::mapping

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_MAP_CREATOR_OPTIONS_H_
