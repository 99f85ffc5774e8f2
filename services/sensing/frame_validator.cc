#include "services/sensing/frame_validator.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/proto_geometry.h"
#include "common/vehicle_id.h"

namespace rackscan::sensing {
namespace {

// Poses farther than this from the map origin on some axis are malformed, metres: no map frame in use spans
// more (UTM northings stay below 1e7 m). A localisation glitch of 5e8 m once crashed vehicle detection.
constexpr double kMaxAbsPoseCoordinateM = 1e7;

bool PositiveFinite(double value) { return std::isfinite(value) && value > 0; }

}  // namespace

FrameVerdict ValidateFrame(const v1::Frame& frame, const FrameLimits& limits) {
  if (!IsValidVehicleId(frame.vehicle_id())) {
    return FrameVerdict::Reject(v1::FRAME_REJECTION_UNKNOWN_VEHICLE, InvalidVehicleIdMessage(frame.vehicle_id()));
  }
  if (frame.stamp_ns() <= 0) {
    return FrameVerdict::Reject(v1::FRAME_REJECTION_LATE_STAMP,
                                absl::StrCat("frame stamp_ns ", frame.stamp_ns(), " must be positive"));
  }
  if (!frame.has_pose() && !frame.has_image() && !frame.has_cloud()) {
    return FrameVerdict::Reject(v1::FRAME_REJECTION_EMPTY, "frame carries no pose, image or cloud");
  }
  if (frame.has_pose()) {
    const absl::StatusOr<Rigid3> pose = FromProto(frame.pose().pose());
    if (!pose.ok()) return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_POSE, std::string(pose.status().message()));
    if (pose->translation().cwiseAbs().maxCoeff() > kMaxAbsPoseCoordinateM) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_POSE,
                                  absl::StrCat("pose position (", pose->translation().x(), ", ", pose->translation().y(),
                                               ", ", pose->translation().z(), ") m is farther than ",
                                               kMaxAbsPoseCoordinateM, " m from the map origin on some axis"));
    }
    if (!std::isfinite(frame.pose().position_sigma_m()) || frame.pose().position_sigma_m() < 0) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_POSE, "pose position_sigma_m must be finite and >= 0");
    }
  }
  if (frame.has_cloud()) {
    if (frame.cloud().point_count() > limits.cloud.max_points) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_TOO_LARGE,
                                  absl::StrCat("cloud has ", frame.cloud().point_count(), " points, more than the limit of ",
                                               limits.cloud.max_points));
    }
    const absl::Status cloud = ValidateCloud(frame.cloud(), limits.cloud);
    if (!cloud.ok()) return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_CLOUD, std::string(cloud.message()));
  }
  for (int i = 0; i < frame.lidars_size(); ++i) {
    const v1::LidarModel& lidar = frame.lidars(i);
    const absl::StatusOr<Rigid3> extrinsics = FromProto(lidar.vehicle_from_lidar());
    if (!extrinsics.ok()) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_CLOUD, absl::StrCat("lidars[", i, "] vehicle_from_lidar: ",
                                                                                    extrinsics.status().message()));
    }
    if (!std::isfinite(lidar.vertical_fov_min_deg()) || !std::isfinite(lidar.vertical_fov_max_deg()) ||
        !(lidar.max_range_m() >= 0 && std::isfinite(lidar.max_range_m()))) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_CLOUD,
                                  absl::StrCat("lidars[", i, "]: vertical_fov_min_deg and vertical_fov_max_deg must be "
                                               "finite and max_range_m finite and >= 0"));
    }
  }
  if (frame.has_image()) {
    if (frame.image().width() > limits.image.max_width || frame.image().height() > limits.image.max_height) {
      return FrameVerdict::Reject(v1::FRAME_REJECTION_TOO_LARGE,
                                  absl::StrCat("image ", frame.image().width(), "x", frame.image().height(),
                                               " exceeds the limit of ", limits.image.max_width, "x",
                                               limits.image.max_height));
    }
    const absl::Status image = limits.full_image_decode ? DecodeImage(frame.image(), limits.image).status()
                                                        : ValidateImageStructure(frame.image(), limits.image);
    if (!image.ok()) return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_IMAGE, std::string(image.message()));
    if (frame.has_camera()) {
      const v1::CameraModel& camera = frame.camera();
      // Without its extrinsics no consumer can place what the camera sees (inventory mapping used to drop
      // such frames while sensing acknowledged them; found in review).
      if (const absl::StatusOr<Rigid3> extrinsics = FromProto(camera.vehicle_from_camera()); !extrinsics.ok()) {
        return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_IMAGE,
                                    absl::StrCat("camera vehicle_from_camera: ", extrinsics.status().message()));
      }
      if (camera.width() != frame.image().width() || camera.height() != frame.image().height()) {
        return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_IMAGE,
                                    absl::StrCat("camera model is ", camera.width(), "x", camera.height(),
                                                 " but the image is ", frame.image().width(), "x",
                                                 frame.image().height()));
      }
      if (!PositiveFinite(camera.fx()) || !PositiveFinite(camera.fy()) || !std::isfinite(camera.cx()) ||
          !std::isfinite(camera.cy())) {
        return FrameVerdict::Reject(v1::FRAME_REJECTION_MALFORMED_IMAGE,
                                    "camera intrinsics fx, fy must be positive and cx, cy finite");
      }
    }
  }
  return FrameVerdict::Accept();
}

}  // namespace rackscan::sensing
