#ifndef RACKSCAN_COMMON_GEOMETRY_H_
#define RACKSCAN_COMMON_GEOMETRY_H_

// The one pose type family of the project (Eigen based). Frames: right-handed, z up; the world frame is
// the warehouse map frame; the vehicle frame has x forward; camera frames follow OpenCV (x right, y down,
// z forward).

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

namespace rackscan {

// A rigid 3D transform target <- source, e.g. map_from_vehicle maps vehicle-frame points into the map.
using Rigid3 = Eigen::Isometry3d;

// True when `transform` is finite and rigid: an orthonormal rotation of determinant 1 within `tolerance` (poses
// often come through float32 messages) and a last row of (0, 0, 0, 1).
inline bool IsFiniteRigid(const Rigid3& transform, double tolerance = 1e-4) {
  if (!transform.matrix().allFinite()) return false;
  const Eigen::Matrix3d rotation = transform.linear();
  const double orthogonality_error = (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm();
  return orthogonality_error < tolerance && std::abs(rotation.determinant() - 1.0) < tolerance &&
         transform.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1));
}

// Wraps an angle to (-pi, pi].
inline double WrapAngleRad(double angle_rad) {
  angle_rad = std::fmod(angle_rad + M_PI, 2.0 * M_PI);
  if (angle_rad <= 0.0) angle_rad += 2.0 * M_PI;
  return angle_rad - M_PI;
}

// A planar pose in the floor plane: x, y in metres and yaw in radians (counter-clockwise from +x).
struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;

  // The planar transform as a 3D rigid transform (rotation about z, no height).
  Rigid3 ToRigid3() const {
    Rigid3 transform = Rigid3::Identity();
    transform.translation() = Eigen::Vector3d(x_m, y_m, 0.0);
    transform.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return transform;
  }

  // this * other: `other` expressed in this pose's frame, mapped to the parent frame.
  Pose2 Compose(const Pose2& other) const {
    const double c = std::cos(yaw_rad);
    const double s = std::sin(yaw_rad);
    return Pose2{x_m + c * other.x_m - s * other.y_m, y_m + s * other.x_m + c * other.y_m,
                 WrapAngleRad(yaw_rad + other.yaw_rad)};
  }

  Pose2 Inverse() const {
    const double c = std::cos(yaw_rad);
    const double s = std::sin(yaw_rad);
    return Pose2{-c * x_m - s * y_m, s * x_m - c * y_m, WrapAngleRad(-yaw_rad)};
  }

  // Maps a point given in this pose's frame to the parent frame.
  Eigen::Vector2d Apply(const Eigen::Vector2d& point) const {
    const double c = std::cos(yaw_rad);
    const double s = std::sin(yaw_rad);
    return Eigen::Vector2d(x_m + c * point.x() - s * point.y(), y_m + s * point.x() + c * point.y());
  }
};

// The planar part of a 3D pose: translation x, y and the yaw of the rotation's x axis.
inline Pose2 ToPose2(const Rigid3& transform) {
  const Eigen::Vector3d x_axis = transform.linear().col(0);
  return Pose2{transform.translation().x(), transform.translation().y(), std::atan2(x_axis.y(), x_axis.x())};
}

// An oriented box: centre, full extents (x = length along yaw, y = width, z = height) and yaw about +z.
struct Cuboid {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
};

// Entry and exit parameters of the ray origin + t * direction, t >= 0, through the axis-aligned box
// |x_k| <= half_extent_k (slab test, in the box's frame; 2D or 3D). False when the ray misses the box or the
// box lies behind the origin. A segment a-b crosses the box when this holds for (a, b - a) with t_enter <= 1.
template <int kDims>
bool IntersectRayWithBox(const Eigen::Matrix<double, kDims, 1>& origin, const Eigen::Matrix<double, kDims, 1>& direction,
                         const Eigen::Matrix<double, kDims, 1>& half_extent, double* t_enter, double* t_exit) {
  constexpr double kParallelEpsilon = 1e-12;
  double t0 = 0.0;
  double t1 = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < kDims; ++axis) {
    if (std::abs(direction[axis]) < kParallelEpsilon) {
      if (std::abs(origin[axis]) > half_extent[axis]) return false;
      continue;
    }
    double ta = (-half_extent[axis] - origin[axis]) / direction[axis];
    double tb = (half_extent[axis] - origin[axis]) / direction[axis];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  *t_enter = t0;
  *t_exit = t1;
  return true;
}

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_GEOMETRY_H_
