#include "services/inventory_mapping/depth/lidar_depth_projector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan::depth {
namespace {

// Larger than any inflation radius: u + 0.5 + kFloorOffset > 0 for every return kept.
constexpr int kFloorOffset = kMaxInflationRadiusPx + 1;

}  // namespace

absl::Status ValidateLidarDepthOptions(const LidarDepthOptions& options) {
  if (!std::isfinite(options.inflation_gain_px_m) || options.inflation_gain_px_m < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "LidarDepthOptions.inflation_gain_px_m must be finite and >= 0, got ", options.inflation_gain_px_m));
  }
  if (options.min_radius_px < 0 || options.max_radius_px < options.min_radius_px ||
      options.max_radius_px > kMaxInflationRadiusPx) {
    return absl::InvalidArgumentError(
        absl::StrCat("LidarDepthOptions needs 0 <= min_radius_px <= max_radius_px <= ", kMaxInflationRadiusPx,
                     ", got min_radius_px ", options.min_radius_px, ", max_radius_px ", options.max_radius_px));
  }
  if (!std::isfinite(options.min_depth_m) || !std::isfinite(options.max_depth_m) || options.min_depth_m <= 0.0 ||
      options.max_depth_m <= options.min_depth_m) {
    return absl::InvalidArgumentError(
        absl::StrCat("LidarDepthOptions needs 0 < min_depth_m < max_depth_m (finite), got ", options.min_depth_m,
                     " and ", options.max_depth_m));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<LidarDepthProjector>> LidarDepthProjector::Create(const PinholeIntrinsics& intrinsics,
                                                                                 const Rigid3& camera_from_vehicle,
                                                                                 const LidarDepthOptions& options) {
  if (auto status = ValidatePinholeIntrinsics(intrinsics); !status.ok()) return status;
  if (auto status = ValidateRigidTransform(camera_from_vehicle, "camera_from_vehicle"); !status.ok()) return status;
  if (auto status = ValidateLidarDepthOptions(options); !status.ok()) return status;
  return std::unique_ptr<LidarDepthProjector>(new LidarDepthProjector(intrinsics, camera_from_vehicle, options));
}

LidarDepthProjector::LidarDepthProjector(const PinholeIntrinsics& intrinsics, const Rigid3& camera_from_vehicle,
                                         const LidarDepthOptions& options)
    : intrinsics_(intrinsics), camera_from_vehicle_(camera_from_vehicle), options_(options) {}

absl::StatusOr<DepthImage> LidarDepthProjector::Project(const PointCloud& cloud_in_vehicle) const {
  if (cloud_in_vehicle.empty()) {
    return absl::InvalidArgumentError("cannot build a depth image from an empty lidar cloud");
  }
  if (!options_.expected_cloud_frame.empty() && cloud_in_vehicle.frame != options_.expected_cloud_frame) {
    return absl::InvalidArgumentError(absl::StrCat("lidar cloud is in frame '", cloud_in_vehicle.frame, "', expected '",
                                                   options_.expected_cloud_frame, "'"));
  }
  const int width = intrinsics_.width_px;
  const int height = intrinsics_.height_px;
  constexpr float kNoReturn = std::numeric_limits<float>::infinity();
  DepthImage result;
  result.depth_m = cv::Mat(height, width, CV_32FC1, cv::Scalar(kNoReturn));
  float* const pixels = result.depth_m.ptr<float>(0);

  // Single precision for speed; lidar coordinates are float already.
  const Eigen::Matrix3f rotation = camera_from_vehicle_.linear().cast<float>();
  const Eigen::Vector3f translation = camera_from_vehicle_.translation().cast<float>();
  const float fx = static_cast<float>(intrinsics_.fx_px);
  const float fy = static_cast<float>(intrinsics_.fy_px);
  const float cx = static_cast<float>(intrinsics_.cx_px);
  const float cy = static_cast<float>(intrinsics_.cy_px);
  const float gain = static_cast<float>(options_.inflation_gain_px_m);
  const float min_depth = static_cast<float>(options_.min_depth_m);
  const float max_depth = static_cast<float>(options_.max_depth_m);
  const float max_radius = static_cast<float>(options_.max_radius_px);
  const int min_radius = options_.min_radius_px;
  const bool list_returns = options_.list_visible_returns;

  for (const CloudPoint& point : cloud_in_vehicle.points) {
    const Eigen::Vector3f in_camera = rotation * Eigen::Vector3f(point.x, point.y, point.z) + translation;
    const float z = in_camera.z();
    // Also false for NaN.
    if (!(z >= min_depth && z <= max_depth) || !std::isfinite(in_camera.x()) || !std::isfinite(in_camera.y())) {
      ++result.points_ignored;
      continue;
    }
    const float inverse_z = 1.0f / z;
    const float u = fx * in_camera.x() * inverse_z + cx;
    const float v = fy * in_camera.y() * inverse_z + cy;
    const float radius_f = gain * inverse_z;
    const int radius =
        std::max(min_radius, radius_f >= max_radius ? options_.max_radius_px : static_cast<int>(radius_f + 0.5f));
    // The pixel whose centre is nearest is floor(u + 0.5). Off-image returns are rejected in float first,
    // so no int can overflow; the kFloorOffset shift makes the truncation a floor for the remaining range.
    const float column_shifted = u + 0.5f;
    const float row_shifted = v + 0.5f;
    if (column_shifted < -static_cast<float>(radius) || column_shifted >= static_cast<float>(width + radius) ||
        row_shifted < -static_cast<float>(radius) || row_shifted >= static_cast<float>(height + radius)) {
      ++result.points_ignored;
      continue;
    }
    const int column = static_cast<int>(column_shifted + kFloorOffset) - kFloorOffset;
    const int row = static_cast<int>(row_shifted + kFloorOffset) - kFloorOffset;
    const int first_column = std::max(0, column - radius);
    const int last_column = std::min(width - 1, column + radius);
    const int first_row = std::max(0, row - radius);
    const int last_row = std::min(height - 1, row + radius);
    for (int r = first_row; r <= last_row; ++r) {
      float* line = pixels + static_cast<ptrdiff_t>(r) * width;
      for (int c = first_column; c <= last_column; ++c) line[c] = std::min(line[c], z);
    }
    if (list_returns && column >= 0 && column < width && row >= 0 && row < height) {
      result.visible_returns.push_back(VisibleReturn{column, row, in_camera});
    }
    ++result.points_used;
  }

  // A return stays visible when no nearer return's square covers its pixel (its own square gives the pixel
  // its depth exactly, so the comparison is exact).
  std::vector<VisibleReturn>& returns = result.visible_returns;
  returns.erase(std::remove_if(returns.begin(), returns.end(),
                               [&](const VisibleReturn& visible) {
                                 return visible.point_camera_m.z() >
                                        pixels[static_cast<ptrdiff_t>(visible.row_px) * width + visible.column_px];
                               }),
                returns.end());
  const int pixel_count = width * height;
  // Branch-free so that it vectorises.
  for (int i = 0; i < pixel_count; ++i) pixels[i] = pixels[i] == kNoReturn ? 0.0f : pixels[i];
  return result;
}

}  // namespace rackscan::depth
