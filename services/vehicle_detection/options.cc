#include "services/vehicle_detection/options.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace rackscan::vehicle_detection {
namespace {

// Sizes beyond these are absurd for a vehicle the model can describe, metres.
constexpr double kMinVehicleSizeM = 0.3;
constexpr double kMaxVehicleSizeM = 30.0;
constexpr double kMaxSpeedLimitMps = 100.0;
constexpr double kMaxLidarHeightM = 10.0;  // Above any vehicle roof or mast.

absl::Status CheckRange(const std::string& name, double value, double low, double high) {
  if (!std::isfinite(value) || value < low || value > high) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, " = ", value, " is out of range; it must lie in [", low, ", ", high, "]"));
  }
  return absl::OkStatus();
}

absl::Status CheckPositiveInt(const std::string& name, int value, int high) {
  if (value <= 0 || value > high) {
    return absl::InvalidArgumentError(absl::StrCat(name, " = ", value, " must lie in [1, ", high, "]"));
  }
  return absl::OkStatus();
}

#define RACKSCAN_RETURN_IF_ERROR_OPT(expr)   \
  do {                                       \
    const absl::Status status_ = (expr);     \
    if (!status_.ok()) return status_;       \
  } while (false)

}  // namespace

KeepOutZone KeepOutZoneOf(const Cuboid& footprint) {
  return KeepOutZone{Pose2{footprint.center_m.x(), footprint.center_m.y(), footprint.yaw_rad}, footprint.size_m.x(),
                     footprint.size_m.y()};
}

std::vector<KeepOutZone> KeepOutZonesOutsideFloor(const Eigen::Vector2d& floor_min_m, const Eigen::Vector2d& floor_max_m) {
  const Eigen::Vector2d size = floor_max_m - floor_min_m;
  const Eigen::Vector2d centre = 0.5 * (floor_min_m + floor_max_m);
  const double depth = kOutsideFloorDepthM;
  return {KeepOutZone{Pose2{centre.x(), floor_min_m.y() - 0.5 * depth, 0.0}, size.x() + 2.0 * depth, depth},
          KeepOutZone{Pose2{centre.x(), floor_max_m.y() + 0.5 * depth, 0.0}, size.x() + 2.0 * depth, depth},
          KeepOutZone{Pose2{floor_min_m.x() - 0.5 * depth, centre.y(), 0.0}, depth, size.y()},
          KeepOutZone{Pose2{floor_max_m.x() + 0.5 * depth, centre.y(), 0.0}, depth, size.y()}};
}

DetectorOptions WarehouseForkliftOptions() {
  DetectorOptions options;
  // The part of a warehouse truck the lidar sees: above the ground threshold, so without a forklift's forks.
  // The simulator's trucks show 1.62 x 1.15 m (forklift: chassis and mast; its 2.3 m footprint includes the
  // forks 5-10 cm above the floor), 1.8 x 0.95 m (tugger) and 1.2 x 0.8 m (cart). The model is the smallest
  // rectangle that holds each of them, 1.8 x 1.15 m. Until 2026-12-25 it was 1.8 x 1.0 m, which left a
  // forklift's sides outside it, so the fit turned the rectangle to take them in: forklifts driving straight
  // were reported up to 50 degrees off (docs/vehicle_detection_history.md, twelfth session). The earlier
  // 2.4 x 1.1 m, taken for a forklift's body, was fitted behind the forklift's mast (its centre 0.3-0.6 m
  // behind the truth) and beyond the others' near faces. Before it, 3.0 x 1.2 m put the fitted centre of
  // smaller vehicles more than the 1 m gate off.
  constexpr double kForkliftLengthM = 1.8;
  constexpr double kForkliftWidthM = 1.15;
  constexpr double kForkliftMaxSpeedMps = 5.0;
  constexpr double kWarehouseRangeM = 40.0;
  options.model.length_m = kForkliftLengthM;
  options.model.width_m = kForkliftWidthM;
  options.model.outside_margin_m = 0.4;
  options.model.surface_thickness_m = 0.2;
  options.motion.max_speed_mps = kForkliftMaxSpeedMps;
  options.motion.max_velocity_change_mps = 1.0;
  options.motion.min_speed_mps = 0.4;
  options.motion.min_difference_interval_s = 0.25;
  options.motion.track_evidence_interval_s = 1.0;
  options.motion.slow_difference_interval_s = 1.0;
  options.differencing.min_new_bins = 2;
  // The AGV's roof lidars (services/simulator/lidar.h).
  constexpr double kAgvLidarHeightM = 2.05;
  options.differencing.lidar_height_m = kAgvLidarHeightM;
  options.max_object_extent_m = 5.0;
  options.ground.max_range_m = kWarehouseRangeM;
  options.clustering.max_range_m = kWarehouseRangeM;
  // Half the narrowest truck's width (the cart's 0.8 m): no truck's centre comes nearer a rack than that. It was
  // 0.5 x 1.0 m - 0.1 m before the model was widened, the same 0.4 m.
  constexpr double kNarrowestTruckWidthM = 0.8;
  options.keep_out_margin_m = 0.5 * kNarrowestTruckWidthM;
  return options;
}

DetectorOptions RoadCarOptions() {
  DetectorOptions options;
  constexpr double kCarLengthM = 4.5;
  constexpr double kCarWidthM = 1.8;
  constexpr double kRoadMaxSpeedMps = 35.0;
  options.model.length_m = kCarLengthM;
  options.model.width_m = kCarWidthM;
  options.motion.max_speed_mps = kRoadMaxSpeedMps;
  options.motion.max_velocity_change_mps = 3.0;
  options.max_object_extent_m = 8.0;
  return options;
}

absl::Status ValidateOptions(const DetectorOptions& options) {
  const auto& g = options.ground;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("ground.num_sectors", g.num_sectors, 4096));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.cell_length_m", g.cell_length_m, 0.05, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.max_range_m", g.max_range_m, 1.0, 500.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.ground_z_at_origin_m", g.ground_z_at_origin_m, -10.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("ground.initial_ground_tolerance_m", g.initial_ground_tolerance_m, 0.0, 5.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.max_slope", g.max_slope, 0.0, 2.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.max_step_m", g.max_step_m, 0.0, 2.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("ground.ground_height_threshold_m", g.ground_height_threshold_m, 0.0, 2.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("ground.max_obstacle_height_m", g.max_obstacle_height_m,
                                          g.ground_height_threshold_m, 50.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("ground.fit_window_cells", g.fit_window_cells, 100));

  const auto& c = options.clustering;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("clustering.cell_size_m", c.cell_size_m, 0.02, 5.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("clustering.max_range_m", c.max_range_m, 1.0, 500.0));
  if (c.max_range_m / c.cell_size_m > 8192.0) {
    return absl::InvalidArgumentError("clustering.max_range_m / clustering.cell_size_m exceeds 8192 cells");
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("clustering.min_points", c.min_points, 100000));

  const auto& v = options.virtual_scan;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("virtual_scan.num_segments", v.num_segments, 36000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("virtual_scan.num_bins", v.num_bins, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("virtual_scan.bin_size_m", v.bin_size_m, 0.01, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("virtual_scan.observation_height_m", v.observation_height_m, 0.1, 100.0));
  if (static_cast<double>(v.num_segments) * v.num_bins > 5e7) {
    return absl::InvalidArgumentError("virtual_scan.num_segments x num_bins exceeds 5e7 bins");
  }

  const auto& d = options.differencing;
  if (d.tolerance_bins < 0 || d.tolerance_segments < 0 || d.tolerance_bins > 20 || d.tolerance_segments > 20) {
    return absl::InvalidArgumentError("differencing.tolerance_bins / tolerance_segments must lie in [0, 20]");
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("differencing.min_new_bins", d.min_new_bins, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("differencing.min_object_points", d.min_object_points, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("differencing.min_new_fraction", d.min_new_fraction, 0.0, 1.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("differencing.lidar_height_m", d.lidar_height_m, 0.0, kMaxLidarHeightM));

  const auto& m = options.model;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.length_m", m.length_m, kMinVehicleSizeM, kMaxVehicleSizeM));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.width_m", m.width_m, kMinVehicleSizeM, kMaxVehicleSizeM));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.sigma_m", m.sigma_m, 0.005, 2.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("model.surface_thickness_m", m.surface_thickness_m, 0.01, std::min(m.length_m, m.width_m)));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.outside_margin_m", m.outside_margin_m, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.c0_length_surface", m.c0_length_surface, 1e-6, 1e3));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.c1_width_surface", m.c1_width_surface, 1e-6, 1e3));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.c2_inside", m.c2_inside, 1e-6, 1e3));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("model.c3_outside", m.c3_outside, -1e3, -1e-6));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("model.max_points", m.max_points, 100000));

  const auto& s = options.scaling_series;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("scaling_series.num_stages", s.num_stages, 50));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("scaling_series.particles_per_stage", s.particles_per_stage, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckPositiveInt("scaling_series.first_stage_multiplier", s.first_stage_multiplier, 100));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("scaling_series.survivors", s.survivors, s.particles_per_stage));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("scaling_series.zoom", s.zoom, 0.05, 0.95));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("scaling_series.final_temperature", s.final_temperature, 1e-3, 1e6));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("scaling_series.initial_temperature", s.initial_temperature, s.final_temperature, 1e6));

  const auto& mo = options.motion;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.max_speed_mps", mo.max_speed_mps, 0.1, kMaxSpeedLimitMps));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.max_yaw_rate_radps", mo.max_yaw_rate_radps, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("motion.velocity_stages", mo.velocity_stages, 50));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckPositiveInt("motion.velocity_particles_per_stage", mo.velocity_particles_per_stage, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.min_speed_mps", mo.min_speed_mps, 0.0, mo.max_speed_mps));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.max_static_score_ratio", mo.max_static_score_ratio, 0.0, 1.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.min_difference_interval_s", mo.min_difference_interval_s, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.track_evidence_interval_s", mo.track_evidence_interval_s, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.slow_difference_interval_s", mo.slow_difference_interval_s, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.slow_max_speed_mps", mo.slow_max_speed_mps, 0.1, mo.max_speed_mps));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("motion.max_static_track_scans", mo.max_static_track_scans, 1000));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.min_previous_score_ratio", mo.min_previous_score_ratio, 0.0, 1.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.min_newly_occupied_fraction", mo.min_newly_occupied_fraction, 0.0, 1.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("motion.max_velocity_change_mps", mo.max_velocity_change_mps, 0.0, kMaxSpeedLimitMps));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("motion.max_scan_interval_s", mo.max_scan_interval_s, 1e-3, 60.0));

  const auto& t = options.tracker;
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("tracker.search_half_extent_m", t.search_half_extent_m, 0.01, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("tracker.search_half_extent_yaw_rad", t.search_half_extent_yaw_rad, 0.0, M_PI));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("tracker.min_support_points", t.min_support_points, 100000));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("tracker.min_score_per_point", t.min_score_per_point, 0.0, 100.0));
  if (t.max_misses < 0 || t.max_misses > 1000) {
    return absl::InvalidArgumentError("tracker.max_misses must lie in [0, 1000]");
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("tracker.position_noise_m", t.position_noise_m, 1e-3, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("tracker.acceleration_noise_mps2", t.acceleration_noise_mps2, 1e-3, 100.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(
      CheckRange("tracker.birth_velocity_sigma_mps", t.birth_velocity_sigma_mps, 1e-3, kMaxSpeedLimitMps));

  if (!options.viewpoint_in_vehicle_m.allFinite()) {
    return absl::InvalidArgumentError("viewpoint_in_vehicle_m must be finite");
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("max_object_extent_m", options.max_object_extent_m, 0.5, 100.0));
  for (size_t i = 0; i < options.keep_out_zones.size(); ++i) {
    const KeepOutZone& zone = options.keep_out_zones[i];
    const std::string name = absl::StrCat("keep_out_zones[", i, "]");
    if (!std::isfinite(zone.center_map.x_m) || !std::isfinite(zone.center_map.y_m) ||
        !std::isfinite(zone.center_map.yaw_rad)) {
      return absl::InvalidArgumentError(name + ".center_map must be finite");
    }
    RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange(name + ".length_m", zone.length_m, 1e-3, 1e4));
    RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange(name + ".width_m", zone.width_m, 1e-3, 1e4));
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("keep_out_margin_m", options.keep_out_margin_m, 0.0, 10.0));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("floor_edge_margin_m", options.floor_edge_margin_m, 0.0, 5.0));
  if (options.floor.has_value()) {
    const FloorRectangle& floor = *options.floor;
    if (!floor.min_m.allFinite() || !floor.max_m.allFinite() ||
        !(floor.max_m.array() - floor.min_m.array() > 2.0 * options.floor_edge_margin_m).all()) {
      return absl::InvalidArgumentError(
          "floor: min_m and max_m must be finite, and the rectangle wider and longer than twice floor_edge_margin_m");
    }
  }
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckPositiveInt("max_points_per_scan", options.max_points_per_scan, 1 << 24));
  RACKSCAN_RETURN_IF_ERROR_OPT(CheckRange("max_abs_coordinate_m", options.max_abs_coordinate_m, 1.0, 1e5));
  return absl::OkStatus();
}

}  // namespace rackscan::vehicle_detection
