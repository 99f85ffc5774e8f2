#include "services/inventory_mapping/map/map_creator_options.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::mapping {
namespace {

absl::Status OutOfRange(const std::string& field, double value, const std::string& allowed) {
  return absl::InvalidArgumentError(
      absl::StrCat("MapCreatorOptions.", field, " = ", value, " is out of range: must be ", allowed));
}

bool InClosed(double value, double low, double high) { return std::isfinite(value) && value >= low && value <= high; }

bool Positive(double value) { return std::isfinite(value) && value > 0.0; }

absl::Status ValidatePosition(const PositionThresholds& position) {
  if (!Positive(position.max_plane_distance_m)) {
    return OutOfRange("position.max_plane_distance_m", position.max_plane_distance_m, "> 0 metres");
  }
  if (position.min_inliers < 3) {
    return OutOfRange("position.min_inliers", position.min_inliers, ">= 3 points");
  }
  if (!InClosed(position.min_inlier_fraction, 0.0, 1.0)) {
    return OutOfRange("position.min_inlier_fraction", position.min_inlier_fraction, "in [0, 1]");
  }
  if (!InClosed(position.max_view_angle_deg, 0.0, 90.0)) {
    return OutOfRange("position.max_view_angle_deg", position.max_view_angle_deg, "in [0, 90] degrees");
  }
  if (!std::isfinite(position.image_side_margin_px) || position.image_side_margin_px < 0.0) {
    return OutOfRange("position.image_side_margin_px", position.image_side_margin_px, ">= 0 pixels");
  }
  if (!InClosed(position.max_rising_behind_fraction, 0.0, 1.0)) {
    return OutOfRange("position.max_rising_behind_fraction", position.max_rising_behind_fraction, "in [0, 1]");
  }
  return absl::OkStatus();
}

}  // namespace

PositionThresholds HighPositionThresholds() {
  PositionThresholds thresholds;
  thresholds.max_plane_distance_m = 5.0;
  thresholds.min_inliers = 60;
  thresholds.min_inlier_fraction = 0.7;
  thresholds.max_view_angle_deg = 60.0;
  thresholds.image_side_margin_px = 20.0;
  return thresholds;
}

PositionThresholds LowPositionThresholds() {
  PositionThresholds thresholds;
  thresholds.max_plane_distance_m = 7.0;
  thresholds.min_inliers = 25;
  thresholds.min_inlier_fraction = 0.5;
  thresholds.max_view_angle_deg = 75.0;
  thresholds.image_side_margin_px = 5.0;
  return thresholds;
}

absl::Status PositionThresholdsFromName(const std::string& name, PositionThresholds* thresholds) {
  if (name == "high") {
    *thresholds = HighPositionThresholds();
    return absl::OkStatus();
  }
  if (name == "low") {
    *thresholds = LowPositionThresholds();
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown position threshold preset \"", name, "\": use \"high\" or \"low\""));
}

absl::Status ValidateMapCreatorOptions(const MapCreatorOptions& options) {
  if (!InClosed(options.tracking_threshold, 0.0, 1.0)) {
    return OutOfRange("tracking_threshold", options.tracking_threshold, "in [0, 1]");
  }
  if (!InClosed(options.detection_threshold, 0.0, 1.0)) {
    return OutOfRange("detection_threshold", options.detection_threshold, "in [0, 1]");
  }
  if (absl::Status status = ValidatePosition(options.position); !status.ok()) return status;
  if (options.min_points < 3) return OutOfRange("min_points", options.min_points, ">= 3 points");
  if (options.sor_mean_k < 1) return OutOfRange("sor_mean_k", options.sor_mean_k, ">= 1 neighbour");
  if (!Positive(options.sor_stddev_multiplier)) {
    return OutOfRange("sor_stddev_multiplier", options.sor_stddev_multiplier, "> 0");
  }
  if (!std::isfinite(options.passthrough_min_depth_m) || options.passthrough_min_depth_m < 0.0) {
    return OutOfRange("passthrough_min_depth_m", options.passthrough_min_depth_m, ">= 0 metres");
  }
  if (!std::isfinite(options.passthrough_max_depth_m) ||
      options.passthrough_max_depth_m <= options.passthrough_min_depth_m) {
    return OutOfRange("passthrough_max_depth_m", options.passthrough_max_depth_m, "> passthrough_min_depth_m (metres)");
  }
  if (!Positive(options.plane_inlier_distance_m)) {
    return OutOfRange("plane_inlier_distance_m", options.plane_inlier_distance_m, "> 0 metres");
  }
  if (options.plane_max_iterations < 1) {
    return OutOfRange("plane_max_iterations", options.plane_max_iterations, ">= 1");
  }
  if (!InClosed(options.max_plane_tilt_deg, 0.0, 90.0)) {
    return OutOfRange("max_plane_tilt_deg", options.max_plane_tilt_deg, "in [0, 90] degrees");
  }
  if (!Positive(options.min_face_size_m)) return OutOfRange("min_face_size_m", options.min_face_size_m, "> 0 metres");
  if (!std::isfinite(options.max_face_size_m) || options.max_face_size_m <= options.min_face_size_m) {
    return OutOfRange("max_face_size_m", options.max_face_size_m, "> min_face_size_m (metres)");
  }
  if (options.plane_fit_attempts < 1) {
    return OutOfRange("plane_fit_attempts", options.plane_fit_attempts, ">= 1");
  }
  if (options.filter_threads < 1) return OutOfRange("filter_threads", options.filter_threads, ">= 1");
  if (!Positive(options.track_key_retention_s)) {
    return OutOfRange("track_key_retention_s", options.track_key_retention_s, "> 0 seconds");
  }
  if (!Positive(options.opposite_face_max_thickness_m)) {
    return OutOfRange("opposite_face_max_thickness_m", options.opposite_face_max_thickness_m, "> 0 metres");
  }
  if (!Positive(options.opposite_face_max_distance_m)) {
    return OutOfRange("opposite_face_max_distance_m", options.opposite_face_max_distance_m, "> 0 metres");
  }
  if (!std::isfinite(options.opposite_face_min_iou) || options.opposite_face_min_iou <= 0.0 ||
      options.opposite_face_min_iou > 1.0) {
    return OutOfRange("opposite_face_min_iou", options.opposite_face_min_iou, "in (0, 1]");
  }
  if (!Positive(options.voxel_size_m)) return OutOfRange("voxel_size_m", options.voxel_size_m, "> 0 metres");
  if (!(options.min_object_depth_m >= 0.0) || !std::isfinite(options.min_object_depth_m)) {
    return OutOfRange("min_object_depth_m", options.min_object_depth_m, ">= 0 metres");
  }
  if (!Positive(options.min_object_size_m)) {
    return OutOfRange("min_object_size_m", options.min_object_size_m, "> 0 metres");
  }
  if (!std::isfinite(options.overlap_threshold) || options.overlap_threshold <= 0.0 ||
      options.overlap_threshold > 1.0) {
    return OutOfRange("overlap_threshold", options.overlap_threshold, "in (0, 1]");
  }
  if (!std::isfinite(options.join_overlap_threshold) || options.join_overlap_threshold <= 0.0 ||
      options.join_overlap_threshold > 1.0) {
    return OutOfRange("join_overlap_threshold", options.join_overlap_threshold, "in (0, 1]");
  }
  if (!std::isfinite(options.opposite_face_top_tolerance_m) || options.opposite_face_top_tolerance_m < 0.0) {
    return OutOfRange("opposite_face_top_tolerance_m", options.opposite_face_top_tolerance_m, ">= 0 metres");
  }
  if (!std::isfinite(options.sliver_top_tolerance_m) || options.sliver_top_tolerance_m < 0.0) {
    return OutOfRange("sliver_top_tolerance_m", options.sliver_top_tolerance_m, ">= 0");
  }
  if (!std::isfinite(options.support_margin_m) || options.support_margin_m < 0.0) {
    return OutOfRange("support_margin_m", options.support_margin_m, ">= 0 metres");
  }
  if (!std::isfinite(options.sliver_max_height_fraction) || options.sliver_max_height_fraction <= 0.0 ||
      options.sliver_max_height_fraction > 1.0) {
    return OutOfRange("sliver_max_height_fraction", options.sliver_max_height_fraction, "in (0, 1]");
  }
  if (!std::isfinite(options.sliver_min_across_overlap) || options.sliver_min_across_overlap <= 0.0 ||
      options.sliver_min_across_overlap > 1.0) {
    return OutOfRange("sliver_min_across_overlap", options.sliver_min_across_overlap, "in (0, 1]");
  }
  if (!InClosed(options.same_track_overlap_threshold, 0.0, options.overlap_threshold)) {
    return OutOfRange("same_track_overlap_threshold", options.same_track_overlap_threshold,
                      "in [0, overlap_threshold]");
  }
  if (!std::isfinite(options.uncertain_delete_radius_m) || options.uncertain_delete_radius_m < 0.0) {
    return OutOfRange("uncertain_delete_radius_m", options.uncertain_delete_radius_m, ">= 0 metres");
  }
  if (!std::isfinite(options.close_discard_distance_m) || options.close_discard_distance_m < 0.0) {
    return OutOfRange("close_discard_distance_m", options.close_discard_distance_m, ">= 0 metres");
  }
  if (!InClosed(options.close_discard_max_view_angle_deg, 0.0, 90.0)) {
    return OutOfRange("close_discard_max_view_angle_deg", options.close_discard_max_view_angle_deg,
                      "in [0, 90] degrees");
  }
  return absl::OkStatus();
}

}  // namespace rackscan::mapping
