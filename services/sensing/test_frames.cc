#include "services/sensing/test_frames.h"

#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/proto_geometry.h"

namespace rackscan::sensing {

v1::Frame MakeTestFrame(const TestFrameSpec& spec) {
  std::mt19937_64 random(spec.seed);
  std::uniform_real_distribution<float> coordinate(-30.0f, 30.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  v1::Frame frame;
  frame.set_vehicle_id(spec.vehicle_id);
  frame.set_sequence(spec.sequence);
  frame.set_stamp_ns(spec.stamp_ns);
  if (spec.with_pose) {
    Rigid3 pose = Rigid3::Identity();
    pose.translation() = Eigen::Vector3d(0.1 * spec.sequence, 2.0, 0.0);
    frame.mutable_pose()->set_stamp_ns(spec.stamp_ns);
    *frame.mutable_pose()->mutable_pose() = ToProto(pose, "map", "base_link");
    frame.mutable_pose()->set_position_sigma_m(0.02);
  }
  if (spec.with_cloud) {
    PointCloud cloud;
    cloud.frame = "base_link";
    cloud.points.resize(spec.points);
    for (CloudPoint& point : cloud.points) point = {coordinate(random), coordinate(random), unit(random) * 5, unit(random)};
    *frame.mutable_cloud() = *EncodeCloud(cloud);
  }
  if (spec.with_image) {
    cv::Mat image(spec.image_height, spec.image_width, CV_8UC3);
    cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
    cv::GaussianBlur(image, image, cv::Size(5, 5), 0);
    *frame.mutable_image() = *EncodeImage(image, v1::IMAGE_ENCODING_PNG, "camera_front");
    v1::CameraModel* camera = frame.mutable_camera();
    camera->set_frame("camera_front");
    camera->set_width(spec.image_width);
    camera->set_height(spec.image_height);
    camera->set_fx(spec.image_width / 2.0);
    camera->set_fy(spec.image_width / 2.0);
    camera->set_cx(spec.image_width / 2.0);
    camera->set_cy(spec.image_height / 2.0);
    v1::Pose3* vehicle_from_camera = camera->mutable_vehicle_from_camera();
    vehicle_from_camera->set_parent_frame("base_link");
    vehicle_from_camera->set_child_frame("camera_front");
    vehicle_from_camera->mutable_rotation()->set_w(1.0);
  }
  return frame;
}

}  // namespace rackscan::sensing
