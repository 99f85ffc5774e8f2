#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_DETECTOR_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_DETECTOR_H_

// The dynamic vehicle detector of Chen et al. (papers/likelihood_field_vehicle_detection.txt) as a library:
// feed it the merged lidar scans of one vehicle in time order and it returns the moving vehicles around it.
//
// Per scan k:
//  1. Ground segmentation (ground_segmentation.h) and object clustering (object_clustering.h); with
//     DetectorOptions::floor the returns of the walls (outside the floor, or within floor_edge_margin_m of its
//     edge) are left out of the objects first.
//  2. The virtual scan, improved or original (virtual_scan.h).
//  3. Scan differencing against the reference scan with ego-motion compensation (scan_differencing.h):
//     dynamic object candidates. The reference is scan k-1 (the paper) or, with
//     motion.min_difference_interval_s > 0, the newest scan at least that much older, so slow vehicles
//     (a forklift at 1 m/s moves half a bin per 10 Hz scan) still change bins.
//  4. Tracks update: each track's rectangle is searched by Scaling Series around its constant-velocity
//     prediction in scan k; the fitted centre updates the track's Kalman filter of position and velocity
//     (constant_velocity_filter.h), which gives the track's pose and velocity. The measurement's covariance
//     holds the slack the points leave the fixed-size rectangle (FittedCentreCovariance). A tentative track (born at k-1) is confirmed when the velocity measured now
//     agrees with the one it was born with within max_velocity_change_mps (motion consistency, the paper's
//     third scan), otherwise dropped. A confirmed track that finds no support coasts for max_misses scans.
//     With motion.track_evidence_interval_s > 0 a confirmed track must keep showing motion evidence (its
//     support in space the older scan saw free) or it is dropped after max_static_track_scans scans.
//  5. Each candidate not explained by a track is fitted (vehicle_fitter.h). Its velocity comes from a
//     particle search of the displacement d in U(-v_max dt, v_max dt)^2 (plus a small yaw change), each
//     particle the fitted rectangle moved back by d and weighted by the measurement model on the reference
//     scan (dt apart); the
//     best particle gives v = d / dt. Motion evidence (after Petrovskaya & Thrun) rejects false positives:
//     the speed is at least min_speed_mps, the static hypothesis (d = 0) scores on the reference scan at most
//     max_static_score_ratio of the best particle, the rectangle scores there at least
//     min_previous_score_ratio of its score in scan k (the object really was there), and at least
//     min_newly_occupied_fraction of its current points lie where the reference scan had nothing occupied (within the
//     differencing tolerance). Survivors
//     become tentative tracks.
//  6. Output: confirmed tracks supported in this scan and moving at least min_speed_mps, each reported at the
//     middle of its rectangle's feasible slide along its axis (vehicle_fitter.h CentreOfFeasibleSlide).
// With keep_out_zones (the static map, e.g. rack footprints) no candidate or track may have its centre in one.
// The output heading is the rectangle's axis closer to the velocity (a rectangle is ambiguous by pi, and by
// pi/2 when the vehicle is shorter than the model and fitted across its travel), pointed along the velocity;
// length_m runs along it, so with the width axis chosen the sides are swapped and the rectangle stays the fit.
// The output velocity is the track's filtered velocity projected onto that heading (no sideways driving).

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/object_clustering.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/scan_differencing.h"
#include "services/vehicle_detection/vehicle_fitter.h"
#include "services/vehicle_detection/virtual_scan.h"

namespace rackscan::vehicle_detection {

struct DynamicVehicle {
  int64_t id = 0;                    // Stable from scan to scan while the track lives; never reused.
  Pose2 pose_map;                    // Rectangle centre, map frame; yaw: the axis closer to the velocity.
  Eigen::Vector2d velocity_map_mps = Eigen::Vector2d::Zero();  // Along the heading (no sideways driving).
  double length_m = 0.0;
  double width_m = 0.0;
  double confidence = 0.0;           // In [0, 1]; see vehicle_detector.cc ConfidenceOf.
  int age_scans = 0;                 // Scans since the vehicle was first fitted.
};

struct ScanStatistics {
  int points = 0;
  int ground_points = 0;
  int obstacle_points = 0;
  int objects = 0;
  int dynamic_candidates = 0;
  int new_bins = 0;
  int vanished_bins = 0;
  int newly_free_bins = 0;
  int newly_occluded_bins = 0;
  int candidate_fits = 0;            // Candidates fitted this scan.
  int candidates_over_fit_limit = 0; // Candidates left unfitted: the scan had more than the detector fits.
  int rejected_by_motion_evidence = 0;
  int rejected_by_consistency = 0;
  int dropped_as_static = 0;         // Confirmed tracks dropped for lack of kept-up motion evidence.
  int rejected_by_keep_out = 0;      // Candidates and tracks whose centre lay in a keep-out zone.
  int tentative_tracks = 0;
  int confirmed_tracks = 0;
};

struct DetectionResult {
  double stamp_s = 0.0;
  std::vector<DynamicVehicle> vehicles;
  ScanStatistics statistics;
};

class VehicleDetector {
 public:
  // INVALID_ARGUMENT when the options fail ValidateOptions.
  static absl::StatusOr<std::unique_ptr<VehicleDetector>> Create(const DetectorOptions& options);
  ~VehicleDetector();

  VehicleDetector(const VehicleDetector&) = delete;
  VehicleDetector& operator=(const VehicleDetector&) = delete;

  // Processes one merged scan: `cloud` in the vehicle frame (x forward, z up, floor near
  // ground.ground_z_at_origin_m), `map_from_vehicle` the vehicle pose at the scan, `stamp_s` in seconds and
  // strictly increasing. INVALID_ARGUMENT (and no state change) for an empty cloud, a non-finite or absurdly
  // far point, more than max_points_per_scan points, a non-finite pose, or a stamp not after the previous.
  // A gap longer than max_scan_interval_s restarts the history. Not thread-safe: one detector per vehicle.
  absl::StatusOr<DetectionResult> ProcessScan(const PointCloud& cloud, const Rigid3& map_from_vehicle,
                                              double stamp_s);
  absl::StatusOr<DetectionResult> ProcessScan(const PointCloud& cloud, const Pose2& map_from_vehicle,
                                              double stamp_s);

  // Forgets all scans and tracks (ids keep counting up).
  void Reset();

  // Products of the last successful ProcessScan, for inspection; null before the first / without a previous.
  const VirtualScan* last_virtual_scan() const;
  const ScanDifference* last_difference() const;
  const DetectorOptions& options() const { return options_; }

 private:
  struct Frame;
  struct Track;

  explicit VehicleDetector(const DetectorOptions& options);
  absl::Status ValidateScan(const PointCloud& cloud, const Rigid3& map_from_vehicle, double stamp_s) const;
  // Obstacle points of `frame` within `radius_m` of `center_map`, thinned to max_points (0: the model's).
  // Points of objects larger than max_object_extent_m (racks, walls) and of flat slivers near the AGV
  // (FlatSliversInBlindZone in the .cc) are left out: no rectangle, neither a new fit nor a track, feeds on
  // them.
  ScanEvidence Gather(const Frame& frame, const Eigen::Vector2d& center_map, double radius_m,
                      int max_points = 0) const;
  // `evidence_reference`: the scan for the tracks' kept-up motion evidence, or null to skip it this scan.
  void UpdateTracks(const Frame& current, const Frame* evidence_reference, double dt_s,
                    ScanStatistics* statistics);
  // The newest kept scan at least `interval_s` older than `stamp_s`, or null.
  const Frame* NewestAtLeast(double stamp_s, double interval_s) const;
  // Share of `points_map` inside the rectangle `pose` (model size plus surface thickness) that lie where
  // `reference` saw free space (IsObservedFree); `*inside` receives how many lay inside.
  double NewlyOccupiedFraction(const std::vector<Eigen::Vector2d>& points_map, const Pose2& pose,
                               const Frame& reference, int* inside) const;
  // Steps 5-6 for the difference's dynamic candidates against `previous`, dt_s older, searching speeds up to
  // max_speed_mps; a candidate inside a track's rectangle grown by explained_margin_m is that track's.
  // Survivors become tentative tracks.
  void DetectCandidates(const Frame& previous, const Frame& current, const ScanDifference& difference,
                        double dt_s, double max_speed_mps, double explained_margin_m, ScanStatistics* statistics);
  uint64_t NextSeed();
  // True when the map-frame point lies in one of options_.keep_out_zones.
  bool InKeepOutZone(const Pose2& pose_map) const;

  DetectorOptions options_;
  ObjectClusterer clusterer_;
  VehicleFitter fitter_;
  std::deque<std::unique_ptr<Frame>> history_;  // Oldest first; the newest is the previous scan.
  GroundSegmentation ground_;  // The current scan's; a member only so its buffers are reused.
  // The virtual scan of the last frame dropped from history_, whose buffers the next scan reuses.
  std::optional<VirtualScan> recycled_scan_;
  std::optional<ScanDifference> last_difference_;
  std::vector<Track> tracks_;
  int64_t next_track_id_ = 1;
  uint64_t seed_counter_ = 0;
  int64_t scans_processed_ = 0;  // scans accepted since the detector was made (the slow differencing's turn)
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_DETECTOR_H_
