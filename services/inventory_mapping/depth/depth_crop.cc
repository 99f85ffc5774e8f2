#include "services/inventory_mapping/depth/depth_crop.h"

#include <cmath>
#include <opencv2/core.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan::depth {
namespace {

constexpr double kMaxPaddingFraction = 0.5;

}  // namespace

absl::Status ValidateDepthCropOptions(const DepthCropOptions& options) {
  for (const auto& [name, value] : {std::pair<const char*, double>{"padding_fraction_x", options.padding_fraction_x},
                                    std::pair<const char*, double>{"padding_fraction_y", options.padding_fraction_y}}) {
    if (!std::isfinite(value) || value < 0.0 || value >= kMaxPaddingFraction) {
      return absl::InvalidArgumentError(absl::StrCat("DepthCropOptions.", name, " must be in [0, 0.5), got ", value));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<DepthCrop> CropDepth(const cv::Mat& depth_m, const ImageBoxPx& box, const DepthCropOptions& options) {
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return absl::InvalidArgumentError("depth image must be a non-empty CV_32FC1 image in metres");
  }
  if (!std::isfinite(box.x_min) || !std::isfinite(box.y_min) || !std::isfinite(box.x_max) ||
      !std::isfinite(box.y_max) || !(box.x_max > box.x_min) || !(box.y_max > box.y_min)) {
    return absl::InvalidArgumentError(absl::StrCat("box must be finite with x_min < x_max and y_min < y_max, got x ",
                                                   box.x_min, "..", box.x_max, ", y ", box.y_min, "..", box.y_max));
  }
  if (auto status = ValidateDepthCropOptions(options); !status.ok()) return status;

  const double pad_x = options.padding_fraction_x * (box.x_max - box.x_min);
  const double pad_y = options.padding_fraction_y * (box.y_max - box.y_min);
  // Pixel i is inside when its centre i lies in [x_min + pad, x_max - pad).
  const double first_column = std::max(0.0, std::ceil(box.x_min + pad_x));
  const double end_column = std::min(static_cast<double>(depth_m.cols), std::ceil(box.x_max - pad_x));
  const double first_row = std::max(0.0, std::ceil(box.y_min + pad_y));
  const double end_row = std::min(static_cast<double>(depth_m.rows), std::ceil(box.y_max - pad_y));

  DepthCrop crop;
  if (end_column <= first_column || end_row <= first_row) {
    crop.depth_m = cv::Mat(0, 0, CV_32FC1);
    return crop;
  }
  crop.roi_px = cv::Rect(static_cast<int>(first_column), static_cast<int>(first_row),
                         static_cast<int>(end_column - first_column), static_cast<int>(end_row - first_row));
  crop.depth_m = depth_m(crop.roi_px).clone();
  crop.valid_pixels = cv::countNonZero(crop.depth_m > 0.0f);
  return crop;
}

absl::StatusOr<PointCloud> BackProjectToCamera(const DepthCrop& crop, const PinholeIntrinsics& intrinsics,
                                               const std::string& frame) {
  if (auto status = ValidatePinholeIntrinsics(intrinsics); !status.ok()) return status;
  if (crop.depth_m.type() != CV_32FC1 || crop.depth_m.rows != crop.roi_px.height ||
      crop.depth_m.cols != crop.roi_px.width) {
    return absl::InvalidArgumentError("depth crop is malformed: its image must be CV_32FC1 of the size of roi_px");
  }
  if (crop.roi_px.x < 0 || crop.roi_px.y < 0 || crop.roi_px.x + crop.roi_px.width > intrinsics.width_px ||
      crop.roi_px.y + crop.roi_px.height > intrinsics.height_px) {
    return absl::InvalidArgumentError(absl::StrCat(
        "depth crop at (", crop.roi_px.x, ", ", crop.roi_px.y, ") size ", crop.roi_px.width, "x", crop.roi_px.height,
        " does not fit the camera image ", intrinsics.width_px, "x", intrinsics.height_px));
  }
  PointCloud cloud;
  cloud.frame = frame;
  cloud.points.reserve(static_cast<size_t>(crop.valid_pixels));
  const double inverse_fx = 1.0 / intrinsics.fx_px;
  const double inverse_fy = 1.0 / intrinsics.fy_px;
  for (int r = 0; r < crop.depth_m.rows; ++r) {
    const float* line = crop.depth_m.ptr<float>(r);
    const double y_factor = (crop.roi_px.y + r - intrinsics.cy_px) * inverse_fy;
    for (int c = 0; c < crop.depth_m.cols; ++c) {
      const float z = line[c];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const double x_factor = (crop.roi_px.x + c - intrinsics.cx_px) * inverse_fx;
      CloudPoint point;
      point.x = static_cast<float>(x_factor * z);
      point.y = static_cast<float>(y_factor * z);
      point.z = z;
      cloud.points.push_back(point);
    }
  }
  return cloud;
}

std::vector<Eigen::Vector3f> ReturnsInCrop(const std::vector<VisibleReturn>& returns, const DepthCrop& crop) {
  std::vector<Eigen::Vector3f> points;
  for (const VisibleReturn& visible : returns) {
    if (crop.roi_px.contains(cv::Point(visible.column_px, visible.row_px))) points.push_back(visible.point_camera_m);
  }
  return points;
}

absl::StatusOr<PointCloud> BackProjectToWorld(const DepthCrop& crop, const PinholeIntrinsics& intrinsics,
                                              const Rigid3& world_from_camera, const std::string& frame) {
  if (auto status = ValidateRigidTransform(world_from_camera, "world_from_camera"); !status.ok()) return status;
  absl::StatusOr<PointCloud> cloud = BackProjectToCamera(crop, intrinsics, frame);
  if (!cloud.ok()) return cloud.status();
  for (CloudPoint& point : cloud->points) {
    const Eigen::Vector3d world = world_from_camera * Eigen::Vector3d(point.x, point.y, point.z);
    point.x = static_cast<float>(world.x());
    point.y = static_cast<float>(world.y());
    point.z = static_cast<float>(world.z());
  }
  return cloud;
}

}  // namespace rackscan::depth
