#include "common/proto_geometry.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

constexpr double kUnitQuaternionTolerance = 1e-3;

bool AllFinite(std::initializer_list<double> values) {
  for (double value : values) {
    if (!std::isfinite(value)) return false;
  }
  return true;
}

}  // namespace

v1::Pose3 ToProto(const Rigid3& transform, const std::string& parent_frame, const std::string& child_frame) {
  v1::Pose3 pose;
  pose.set_parent_frame(parent_frame);
  pose.set_child_frame(child_frame);
  const Eigen::Vector3d& t = transform.translation();
  pose.mutable_translation()->set_x(t.x());
  pose.mutable_translation()->set_y(t.y());
  pose.mutable_translation()->set_z(t.z());
  const Eigen::Quaterniond q(transform.rotation());
  pose.mutable_rotation()->set_w(q.w());
  pose.mutable_rotation()->set_x(q.x());
  pose.mutable_rotation()->set_y(q.y());
  pose.mutable_rotation()->set_z(q.z());
  return pose;
}

absl::StatusOr<Rigid3> FromProto(const v1::Pose3& pose) {
  const auto& t = pose.translation();
  const auto& r = pose.rotation();
  if (!AllFinite({t.x(), t.y(), t.z(), r.w(), r.x(), r.y(), r.z()})) {
    return absl::InvalidArgumentError(
        absl::StrCat("pose ", pose.parent_frame(), " <- ", pose.child_frame(), " has a NaN or infinite value"));
  }
  const Eigen::Quaterniond q(r.w(), r.x(), r.y(), r.z());
  if (std::fabs(q.norm() - 1.0) > kUnitQuaternionTolerance) {
    return absl::InvalidArgumentError(absl::StrCat("pose ", pose.parent_frame(), " <- ", pose.child_frame(),
                                                   " has a rotation quaternion of length ", q.norm(),
                                                   "; it must be a unit quaternion (identity is w = 1)"));
  }
  Rigid3 transform = Rigid3::Identity();
  transform.linear() = q.normalized().toRotationMatrix();
  transform.translation() = Eigen::Vector3d(t.x(), t.y(), t.z());
  return transform;
}

v1::Pose2 ToProto(const Pose2& pose, const std::string& frame) {
  v1::Pose2 message;
  message.set_frame(frame);
  message.set_x_m(pose.x_m);
  message.set_y_m(pose.y_m);
  message.set_yaw_rad(pose.yaw_rad);
  return message;
}

absl::StatusOr<Pose2> FromProto(const v1::Pose2& pose) {
  if (!AllFinite({pose.x_m(), pose.y_m(), pose.yaw_rad()})) {
    return absl::InvalidArgumentError(absl::StrCat("2D pose in ", pose.frame(), " has a NaN or infinite value"));
  }
  return Pose2{pose.x_m(), pose.y_m(), WrapAngleRad(pose.yaw_rad())};
}

v1::Cuboid ToProto(const Cuboid& cuboid, const std::string& frame) {
  v1::Cuboid message;
  message.set_frame(frame);
  message.mutable_center()->set_x(cuboid.center_m.x());
  message.mutable_center()->set_y(cuboid.center_m.y());
  message.mutable_center()->set_z(cuboid.center_m.z());
  message.mutable_size()->set_x(cuboid.size_m.x());
  message.mutable_size()->set_y(cuboid.size_m.y());
  message.mutable_size()->set_z(cuboid.size_m.z());
  message.set_yaw_rad(cuboid.yaw_rad);
  return message;
}

absl::StatusOr<Cuboid> FromProto(const v1::Cuboid& cuboid) {
  const auto& c = cuboid.center();
  const auto& s = cuboid.size();
  if (!AllFinite({c.x(), c.y(), c.z(), s.x(), s.y(), s.z(), cuboid.yaw_rad()})) {
    return absl::InvalidArgumentError("cuboid has a NaN or infinite value");
  }
  if (s.x() < 0 || s.y() < 0 || s.z() < 0) return absl::InvalidArgumentError("cuboid has a negative size");
  return Cuboid{Eigen::Vector3d(c.x(), c.y(), c.z()), Eigen::Vector3d(s.x(), s.y(), s.z()), cuboid.yaw_rad()};
}

}  // namespace rackscan
