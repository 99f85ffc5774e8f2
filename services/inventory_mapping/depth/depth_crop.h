#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_DEPTH_CROP_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_DEPTH_CROP_H_

// The depth pixels of one tracked box (Algorithm 1, line 7: "depth with padding") and their
// back-projection to a point cloud in the camera and world frames (line 8 and 10).

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/inventory_mapping/depth/lidar_depth_projector.h"
#include "services/inventory_mapping/depth/pinhole_intrinsics.h"

namespace rackscan::depth {

// An axis-aligned image box in the pixel coordinates of PinholeIntrinsics (pixel centres at integers), e.g. a
// track's box: x_min < x_max, y_min < y_max.
struct ImageBoxPx {
  double x_min = 0.0;
  double y_min = 0.0;
  double x_max = 0.0;
  double y_max = 0.0;
};

struct DepthCropOptions {
  // Each side of the box moves inwards by this fraction of the box width (left and right) or height (top
  // and bottom) before cropping, to drop background pixels at the box border. Unitless, in [0, 0.5).
  double padding_fraction_x = 0.1;
  double padding_fraction_y = 0.1;
};

absl::Status ValidateDepthCropOptions(const DepthCropOptions& options);

struct DepthCrop {
  // The cropped pixels in full-image coordinates (may be empty when the shrunken box misses the image).
  cv::Rect roi_px;
  // CV_32FC1 copy of the depth image inside roi_px (metres, 0 = no data).
  cv::Mat depth_m;
  // Pixels of the crop with depth > 0.
  int64_t valid_pixels = 0;
};

// Crops `depth_m` (CV_32FC1, as LidarDepthProjector makes it) to the pixels whose centres lie inside the
// padded box. INVALID_ARGUMENT for an empty or wrongly typed depth image, a box with a non-finite
// coordinate or x_max <= x_min / y_max <= y_min, or bad options. A box outside the image gives an empty crop.
absl::StatusOr<DepthCrop> CropDepth(const cv::Mat& depth_m, const ImageBoxPx& box, const DepthCropOptions& options);

// One point per valid crop pixel (column i, row j, depth z): ((i - cx) z / fx, (j - cy) z / fy, z), in the
// camera frame (OpenCV axes, metres), `frame` recorded in the cloud. Intensity is 0. INVALID_ARGUMENT for bad
// intrinsics or a crop that does not lie inside the intrinsics' image.
absl::StatusOr<PointCloud> BackProjectToCamera(const DepthCrop& crop, const PinholeIntrinsics& intrinsics,
                                               const std::string& frame = "camera");

// The camera-frame points of the visible returns (LidarDepthProjector's DepthImage::visible_returns) whose
// pixel lies in the crop: one point per lidar return, where BackProjectToCamera gives one per pixel its
// square covers.
std::vector<Eigen::Vector3f> ReturnsInCrop(const std::vector<VisibleReturn>& returns, const DepthCrop& crop);

// BackProjectToCamera() followed by world_from_camera (checked to be rigid); `frame` names the world frame.
absl::StatusOr<PointCloud> BackProjectToWorld(const DepthCrop& crop, const PinholeIntrinsics& intrinsics,
                                              const Rigid3& world_from_camera, const std::string& frame = "map");

}  // namespace rackscan::depth

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_DEPTH_CROP_H_
