#include "services/simulator/vehicle/sim_frame_converter.h"

#include <cmath>

#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/proto_geometry.h"

namespace rackscan::sim {
namespace {

constexpr double kNanosPerSecond = 1e9;

}  // namespace

absl::StatusOr<v1::Frame> ToWireFrame(const SensorFrame& frame, const SimulatorOptions& simulator_options,
                                      const FrameConversionOptions& options) {
  v1::Frame wire;
  wire.set_vehicle_id(frame.vehicle_id);
  wire.set_sequence(static_cast<uint64_t>(frame.sequence));
  const int64_t stamp_ns = options.epoch_offset_ns + std::llround(frame.stamp_s * kNanosPerSecond);
  wire.set_stamp_ns(stamp_ns);
  wire.mutable_pose()->set_stamp_ns(stamp_ns);
  *wire.mutable_pose()->mutable_pose() = ToProto(frame.localization_pose.ToRigid3(), "map", "base_link");
  wire.mutable_pose()->set_position_sigma_m(options.position_sigma_m);
  if (frame.has_image) {
    absl::StatusOr<v1::Image> image = EncodeImage(frame.image_bgr, options.image_encoding, "camera_front");
    if (!image.ok()) return image.status();
    *wire.mutable_image() = std::move(*image);
    v1::CameraModel* camera = wire.mutable_camera();
    camera->set_frame("camera_front");
    camera->set_width(frame.camera.width);
    camera->set_height(frame.camera.height);
    camera->set_fx(frame.camera.fx);
    camera->set_fy(frame.camera.fy);
    camera->set_cx(frame.camera.cx);
    camera->set_cy(frame.camera.cy);
    *camera->mutable_vehicle_from_camera() = ToProto(frame.base_from_camera, "base_link", "camera_front");
  }
  if (frame.has_lidar) {
    absl::StatusOr<v1::PointCloud> cloud = EncodeCloud(frame.lidar);
    if (!cloud.ok()) return cloud.status();
    *wire.mutable_cloud() = std::move(*cloud);
    for (const LidarSpec& spec : simulator_options.lidar.sensors) {
      v1::LidarModel* lidar = wire.add_lidars();
      lidar->set_frame(spec.name);
      lidar->set_rings(spec.layers);
      lidar->set_columns(spec.columns);
      lidar->set_vertical_fov_min_deg(-spec.vertical_fov_deg / 2);
      lidar->set_vertical_fov_max_deg(spec.vertical_fov_deg / 2);
      lidar->set_max_range_m(spec.max_range_m);
      *lidar->mutable_vehicle_from_lidar() = ToProto(spec.base_from_sensor(), "base_link", spec.name);
    }
  }
  return wire;
}

}  // namespace rackscan::sim
