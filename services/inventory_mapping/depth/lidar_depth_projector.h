#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_LIDAR_DEPTH_PROJECTOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_LIDAR_DEPTH_PROJECTOR_H_

// Lidar to camera depth image (paper III.D, Fig. 4; Algorithm 1 line 5): every lidar return is moved into
// the camera frame, projected through the pinhole model and splatted as a square of side 2r + 1 pixels
// centred on its pixel, with r = clamp(round(k / depth), r_min, r_max): close returns cover more pixels, so
// near surfaces give a dense depth image while far ones do not bleed over their neighbours. Each pixel keeps
// the nearest depth that covers it (z-buffer), so the lidar's view "through" foreground objects does not
// leak background depth into them.

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/inventory_mapping/depth/pinhole_intrinsics.h"

namespace rackscan::depth {

struct LidarDepthOptions {
  // Inflation gain k in pixel-metres: a return at depth z covers a square of radius round(k / z) pixels
  // (before clamping). 0 disables inflation.
  // The default fills the ~10 px gaps between the rings of a 16-ring lidar (2 degrees) seen by a 640 px,
  // 90 degree camera at about 1.5 m and leaves returns beyond 16 m unsplatted.
  double inflation_gain_px_m = 8.0;
  // Clamp of the inflation radius in pixels: 0 <= min_radius_px <= max_radius_px <= kMaxInflationRadiusPx.
  int min_radius_px = 0;
  int max_radius_px = 6;
  // Returns with camera depth (z) outside [min_depth_m, max_depth_m] are ignored (metres, 0 < min < max).
  double min_depth_m = 0.1;
  double max_depth_m = 80.0;
  // When non-empty, PointCloud::frame must equal it (e.g. "base_link"); guards against a cloud in the
  // wrong frame. Empty: not checked.
  std::string expected_cloud_frame;
  // Also fill DepthImage::visible_returns (about a quarter more time for Project; depth_benchmark).
  bool list_visible_returns = false;
};

inline constexpr int kMaxInflationRadiusPx = 64;

// INVALID_ARGUMENT naming the field when an option is out of range.
absl::Status ValidateLidarDepthOptions(const LidarDepthOptions& options);

// A lidar return as the depth image shows it: the pixel its point projects to, and the point.
struct VisibleReturn {
  int column_px = 0;
  int row_px = 0;
  Eigen::Vector3f point_camera_m = Eigen::Vector3f::Zero();  // camera frame (OpenCV axes), metres
};

struct DepthImage {
  // CV_32FC1, height_px x width_px: camera-frame z (metres, along the optical axis) of the nearest return
  // covering the pixel; 0 where no return does.
  cv::Mat depth_m;
  // With LidarDepthOptions::list_visible_returns: the returns whose own pixel is on the image and shows their
  // depth (no nearer return's square covers it), one entry per return, in input order; empty otherwise. Unlike the pixels of depth_m, each is one measurement: a return
  // splatted over (2r + 1)^2 pixels appears here once.
  std::vector<VisibleReturn> visible_returns;
  // Returns that landed on the image (their square overlaps it) within the depth range.
  int64_t points_used = 0;
  // Returns ignored: non-finite, out of the depth range (behind the camera included) or off the image.
  int64_t points_ignored = 0;
};

// Thread-compatible: Project() is const and may be called from several threads at once.
class LidarDepthProjector {
 public:
  // camera_from_vehicle maps vehicle-frame points (the lidar cloud's frame) into the camera frame (OpenCV:
  // x right, y down, z forward). INVALID_ARGUMENT for bad intrinsics, a non-rigid or non-finite transform,
  // or bad options.
  static absl::StatusOr<std::unique_ptr<LidarDepthProjector>> Create(const PinholeIntrinsics& intrinsics,
                                                                     const Rigid3& camera_from_vehicle,
                                                                     const LidarDepthOptions& options);

  LidarDepthProjector(const LidarDepthProjector&) = delete;
  LidarDepthProjector& operator=(const LidarDepthProjector&) = delete;

  // The depth image of one cloud given in the vehicle frame. INVALID_ARGUMENT for an empty cloud or one in
  // another frame than options.expected_cloud_frame. Non-finite points are skipped and counted.
  absl::StatusOr<DepthImage> Project(const PointCloud& cloud_in_vehicle) const;

  const PinholeIntrinsics& intrinsics() const { return intrinsics_; }
  const Rigid3& camera_from_vehicle() const { return camera_from_vehicle_; }

 private:
  LidarDepthProjector(const PinholeIntrinsics& intrinsics, const Rigid3& camera_from_vehicle,
                      const LidarDepthOptions& options);

  PinholeIntrinsics intrinsics_;
  Rigid3 camera_from_vehicle_;
  LidarDepthOptions options_;
};

}  // namespace rackscan::depth

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_LIDAR_DEPTH_PROJECTOR_H_
