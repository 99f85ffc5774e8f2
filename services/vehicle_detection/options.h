#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_OPTIONS_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_OPTIONS_H_

// Options of the dynamic vehicle detector (papers/likelihood_field_vehicle_detection.txt). Plain structs with
// units in the names and defaults in one place; the lead maps them to a typed proto later. Two presets,
// WarehouseForkliftOptions() and RoadCarOptions(), fill in the vehicle size and the velocity prior.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "common/geometry.h"

namespace rackscan::vehicle_detection {

// Which 2D virtual scan (and with it which measurement model) the detector uses.
enum class VirtualScanType {
  // Chen et al.: per object free / occupied / occluded bins, fitted with the likelihood-field model.
  kImproved,
  // Petrovskaya & Thrun: the nearest range per segment, fitted with their ray (virtual scan) model.
  kOriginal,
};

// Ground segmentation on a polar grid around the vehicle origin (see ground_segmentation.h).
struct GroundSegmentationOptions {
  int num_sectors = 360;                    // Angular sectors over 2 pi.
  double cell_length_m = 0.5;               // Radial length of one polar cell.
  double max_range_m = 80.0;                // Points farther (in xy) are ignored.
  double ground_z_at_origin_m = 0.0;        // Expected floor height at the vehicle origin, vehicle frame.
  double initial_ground_tolerance_m = 0.4;  // The first ground cell must lie this close to that height.
  double max_slope = 0.25;                  // Largest rise over run between ground cells (0.25 = 14 deg).
  double max_step_m = 0.06;                 // Height jump allowed between neighbouring ground cells on top.
  double ground_height_threshold_m = 0.15;  // Points at most this high above the local ground are ground.
  double max_obstacle_height_m = 3.5;       // Points higher above the local ground are ignored (ceilings).
  int fit_window_cells = 5;                 // The local ground line is fitted to this many last ground cells.
};

// Connected components of occupied cells on a 2D grid (see object_clustering.h).
struct ClusteringOptions {
  double cell_size_m = 0.25;  // Grid cell edge; cells sharing an edge or corner join one object.
  double max_range_m = 80.0;  // Grid half-size around the vehicle origin.
  int min_points = 4;         // Smaller components are dropped as noise.
};

// The polar virtual scan (see virtual_scan.h); the paper's 720 x 400 bins of 0.2 m.
struct VirtualScanOptions {
  VirtualScanType type = VirtualScanType::kImproved;
  int num_segments = 720;
  int num_bins = 400;
  double bin_size_m = 0.2;
  // Returns at most this high above the ground show how far the lidar saw at vehicle height; higher ones
  // (over the top of a rack) do not observe the space behind what they pass over, metres.
  double observation_height_m = 2.5;
};

// Scan differencing with ego-motion compensation (see scan_differencing.h).
struct DifferencingOptions {
  // A bin is "new" only when no bin this close (range bins, segments) was occupied in the previous scan;
  // this absorbs the aliasing of two polar grids that moved against each other.
  int tolerance_bins = 1;
  int tolerance_segments = 1;
  int min_new_bins = 3;            // An object with fewer new bins is not a dynamic candidate.
  int min_object_points = 10;      // ... nor one with fewer points (fragments seen through gaps).
  double min_new_fraction = 0.05;  // ... nor one whose new bins are a smaller share of its occupied bins.
  // Height of the lidar above the floor, metres; > 0 turns on the near blind-zone test of the new bins
  // (scan_differencing.h), 0 leaves it off (the paper).
  double lidar_height_m = 0.0;
  // With lidar_height_m > 0: a new bin of DifferenceScans must also have been seen past the shadows of the
  // objects nearer in its segment of the previous scan (scan_differencing.h). The detector turns it on for its slow
  // differencing only (MotionOptions::slow_difference_interval_s; vehicle_detector.cc says why).
  bool shadow_test = false;
};

// The vehicle model: fixed rectangle and the weights of both measurement models.
struct MeasurementModelOptions {
  double length_m = 4.5;               // Vehicle length L (along its heading).
  double width_m = 1.8;                // Vehicle width W.
  double sigma_m = 0.08;               // Standard deviation of each point's 2D Gaussian (Eq. 1).
  double surface_thickness_m = 0.25;   // Delta: thickness of the visible length / width surface strips.
  double outside_margin_m = 0.6;       // Width of the "outside" ring R3 around the vehicle.
  double c0_length_surface = 1.0;      // Weight of the visible length surface R0 (> 0).
  double c1_width_surface = 1.0;       // Weight of the visible width surface R1 (> 0).
  double c2_inside = 0.3;              // Weight of the inside R2 (> 0).
  double c3_outside = -1.5;            // Weight of the outside ring R3 (< 0).
  int max_points = 160;                // Points per evaluation are thinned to at most this many.
  // Petrovskaya & Thrun's ray model on the original virtual scan, per ray (segment), log units.
  double ray_surface_score = 1.0;      // The measured range falls on the vehicle's visible surface.
  double ray_outside_score = -1.0;     // The measured range falls in the free ring around the vehicle.
  double ray_inside_score = -1.5;      // The ray passes through the visible surface into the vehicle.
  double ray_occluded_score = 0.0;     // The ray ends before the vehicle: no information.
};

// Scaling Series importance sampling (Petrovskaya 2011), used for the pose fit and the velocity search.
struct ScalingSeriesOptions {
  int num_stages = 9;             // Each stage shrinks the sampling neighbourhood by `zoom`.
  int particles_per_stage = 64;
  int first_stage_multiplier = 4;  // Stage 0 draws this many times particles_per_stage (the widest search).
  int survivors = 8;              // Best particles kept as parents of the next stage.
  double zoom = 0.5;              // Neighbourhood half-extent factor per stage.
  double initial_temperature = 8.0;  // Annealing temperature (log-likelihood units) of the first stage ...
  double final_temperature = 1.0;    // ... down to this at the last stage.
};

// Velocity particle filter, motion evidence and motion consistency (see vehicle_detector.h).
struct MotionOptions {
  double max_speed_mps = 35.0;           // Uniform velocity prior U(-max, max) per axis against the previous scan.
  double max_yaw_rate_radps = 1.0;       // Heading change searched between scans.
  int velocity_stages = 9;               // Scaling Series stages of the velocity search.
  int velocity_particles_per_stage = 64;
  double min_speed_mps = 0.5;            // Motion evidence: slower candidates are rejected as static.
  double max_static_score_ratio = 0.8;   // Motion evidence: the unmoved rectangle must score at most this share
                                         // of the best displacement on the previous scan (else it may be static).
  double min_previous_score_ratio = 0.4;  // Motion evidence: the fit on the previous scan must score this
                                          // share of the fit on the current scan.
  double min_newly_occupied_fraction = 0.1;  // Motion evidence: share of the current fit's points in bins the
                                             // previous scan had not occupied (within the differencing tolerance).
  double max_velocity_change_mps = 1.5;  // Motion consistency: velocity change allowed on the third scan.
  double max_scan_interval_s = 0.5;      // A longer gap between stamps restarts the history.
  double min_difference_interval_s = 0.0;  // Difference against the newest scan at least this old (0: the
                                           // previous scan, as in the paper).
  // A second differencing for slow vehicles (an addition to the paper; seconds, 0: off): objects that were
  // no candidate of the first differencing and lie clear of every track are also differenced against the
  // newest scan at least this old and, when they show new bins there, become candidates with that scan as their
  // reference. A truck following the AGV at its walking pace moves less in min_difference_interval_s than the
  // differencing's bin tolerance.
  double slow_difference_interval_s = 0.0;
  // The speeds the second differencing searches (m/s, 0.1..max_speed_mps): a faster vehicle moves beyond the
  // bin tolerance within min_difference_interval_s and is the first differencing's.
  double slow_max_speed_mps = 1.2;
  // Motion evidence kept up over a track's life (an addition to the paper, which checks it at birth only):
  // a confirmed track whose support points lie less than min_newly_occupied_fraction in space that the scan
  // at least track_evidence_interval_s older saw free, for more than max_static_track_scans scans in a row,
  // is dropped. It stops a rectangle that stays on static structure from being reported on. 0 s: off.
  double track_evidence_interval_s = 0.0;
  int max_static_track_scans = 3;
};

// The tracker that keeps ids stable from scan to scan.
struct TrackerOptions {
  double search_half_extent_m = 0.5;      // Position search around the constant-velocity prediction.
  double search_half_extent_yaw_rad = 0.15;
  int min_support_points = 8;             // Points on the fitted rectangle needed to count a hit.
  double min_score_per_point = 0.05;      // Mean log-likelihood per support point needed to count a hit.
  int max_misses = 2;                     // A track is dropped after this many scans without a hit.
  // A track's position and velocity are filtered (constant_velocity_filter.h) with these noises: the fitted
  // rectangle centre's error (metres; the slack the points leave along the rectangle's axes is added to it,
  // FittedCentreCovariance) and the vehicles' acceleration (m/s^2), each a standard deviation per axis.
  double position_noise_m = 0.15;
  double acceleration_noise_mps2 = 1.0;
  // How uncertain the velocity of a new track (from the displacement search) is taken to be, m/s per axis.
  double birth_velocity_sigma_mps = 0.5;
};

// A map-frame rectangle no vehicle centre can lie in, such as a rack's footprint from the warehouse layout.
struct KeepOutZone {
  Pose2 center_map;  // centre and orientation of the rectangle (x along its length)
  double length_m = 0.0;
  double width_m = 0.0;
};

// The floor-plane footprint of a static cuboid (a rack, a building column) as a keep-out zone.
KeepOutZone KeepOutZoneOf(const Cuboid& footprint);

// Keep-out zones covering everything outside the floor rectangle [floor_min_m, floor_max_m] (map frame) out to
// kOutsideFloorDepthM beyond it: the walls and what lies past them, where no vehicle's centre can be. Each
// side's zone reaches past the corners, so every point outside the rectangle (within that depth) lies in one.
inline constexpr double kOutsideFloorDepthM = 10.0;
std::vector<KeepOutZone> KeepOutZonesOutsideFloor(const Eigen::Vector2d& floor_min_m, const Eigen::Vector2d& floor_max_m);

// The building's floor, an axis-aligned rectangle in the map frame (the warehouse layout's `floor`).
struct FloorRectangle {
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
};

struct DetectorOptions {
  GroundSegmentationOptions ground;
  ClusteringOptions clustering;
  VirtualScanOptions virtual_scan;
  DifferencingOptions differencing;
  MeasurementModelOptions model;
  ScalingSeriesOptions scaling_series;
  MotionOptions motion;
  TrackerOptions tracker;
  // The point the lidar views from, vehicle frame (x forward), for the visible-edge test, metres.
  Eigen::Vector2d viewpoint_in_vehicle_m = Eigen::Vector2d::Zero();
  // Objects whose xy extent (diagonal) is larger than this (walls, racks) are never fitted, and their points
  // support no track, metres.
  double max_object_extent_m = 8.0;
  // The static map's keep-out zones (an addition to the paper, which has no map): a candidate fitted with
  // its centre in a zone is rejected, and a track whose centre moves into one is dropped. Empty: none.
  std::vector<KeepOutZone> keep_out_zones;
  // The zones are grown by this much on every side when a centre is tested: a vehicle's centre stays at
  // least half its width away from a rack, so a centre closer than that is a rack edge seen from a moving
  // viewpoint, not a vehicle. The forklift preset: half the narrowest truck's width (a cart's 0.8 m). Metres,
  // >= 0.
  double keep_out_margin_m = 0.0;
  // The building's floor (an addition to the paper, from the static map): obstacle returns outside it, or within
  // floor_edge_margin_m inside its edge, are the walls and what stands past them, and are left out of the
  // objects. Clustering joins points up to about half a metre apart (8-connected 0.25 m cells), so without it a
  // truck passing 0.4 m from a wall (a forklift in a 2 m side lane) is one object with the wall, too large to
  // be fitted. Empty: the walls are clustered like everything else. Metres, margin in [0, 5].
  std::optional<FloorRectangle> floor;
  double floor_edge_margin_m = 0.15;
  int max_points_per_scan = 1 << 20;         // Larger scans are rejected as absurd.
  double max_abs_coordinate_m = 1000.0;      // Points farther from the vehicle origin are rejected.
  uint64_t seed = 1;                         // Seeds every sampler; results are deterministic given it.
};

// The seen body of a warehouse truck (1.8 m x 1.15 m, without a forklift's forks) with a +-5 m/s velocity prior,
// 40 m range.
DetectorOptions WarehouseForkliftOptions();
// A passenger car (4.5 m x 1.8 m) with the paper's +-35 m/s velocity prior.
DetectorOptions RoadCarOptions();

// OK, or INVALID_ARGUMENT naming the first field that is out of range (e.g. a vehicle 0 m or 100 m long).
absl::Status ValidateOptions(const DetectorOptions& options);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_OPTIONS_H_
