#include "services/inventory_mapping/map/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rackscan::mapping::testing {
namespace {

constexpr double kNoHit = std::numeric_limits<double>::infinity();
constexpr double kMinCornerDepthM = 0.05;
constexpr double kParallelEpsilon = 1e-12;
// Rays tried per requested point before giving up (a box mostly hidden yields few hits).
constexpr int kAttemptsPerPoint = 8;

// Ray parameter of the first hit of origin + t * direction (t > 0) on the box, kNoHit if none.
double RayHit(const Cuboid& box, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  const Eigen::Matrix3d box_from_world =
      Eigen::AngleAxisd(box.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix().transpose();
  const Eigen::Vector3d o = box_from_world * (origin - box.center_m);
  const Eigen::Vector3d d = box_from_world * direction;
  double t_min = -kNoHit;
  double t_max = kNoHit;
  for (int axis = 0; axis < 3; ++axis) {
    const double half = 0.5 * box.size_m[axis];
    if (std::abs(d[axis]) < kParallelEpsilon) {
      if (std::abs(o[axis]) > half) return kNoHit;
      continue;
    }
    const double t1 = (-half - o[axis]) / d[axis];
    const double t2 = (half - o[axis]) / d[axis];
    t_min = std::max(t_min, std::min(t1, t2));
    t_max = std::min(t_max, std::max(t1, t2));
  }
  if (t_max < t_min || t_min <= 0.0) return kNoHit;
  return t_min;
}

}  // namespace

Rigid3 LookingCameraPose(const Eigen::Vector3d& position_m, double yaw_rad) {
  const Eigen::Vector3d forward(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  const Eigen::Vector3d right(std::sin(yaw_rad), -std::cos(yaw_rad), 0.0);
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  Rigid3 pose = Rigid3::Identity();
  pose.linear().col(0) = right;
  pose.linear().col(1) = down;
  pose.linear().col(2) = forward;
  pose.translation() = position_m;
  return pose;
}

FrameObservation MakeFrame(const std::string& vehicle_id, int64_t stamp_ns, const Rigid3& world_from_camera,
                           const SyntheticCamera& camera) {
  FrameObservation frame;
  frame.vehicle_id = vehicle_id;
  frame.stamp_ns = stamp_ns;
  frame.world_from_camera = world_from_camera;
  const Eigen::Vector3d forward = world_from_camera.linear().col(2);
  Pose2 vehicle{world_from_camera.translation().x(), world_from_camera.translation().y(),
                std::atan2(forward.y(), forward.x())};
  frame.world_from_vehicle = vehicle.ToRigid3();
  frame.image_width = camera.width_px;
  frame.image_height = camera.height_px;
  return frame;
}

std::optional<TrackObservation> ObserveBox(const std::vector<Cuboid>& boxes, int target,
                                           const Rigid3& world_from_camera, const SyntheticCamera& camera,
                                           int64_t track_id, float confidence, int point_count, double noise_stddev_m,
                                           std::mt19937* rng) {
  const Cuboid& box = boxes[target];
  const Rigid3 camera_from_world = world_from_camera.inverse();
  const Eigen::Matrix3d world_from_box = Eigen::AngleAxisd(box.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  double u_min = kNoHit, v_min = kNoHit, u_max = -kNoHit, v_max = -kNoHit;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
    const Eigen::Vector3d world = box.center_m + world_from_box * (0.5 * box.size_m.cwiseProduct(sign));
    const Eigen::Vector3d in_camera = camera_from_world * world;
    if (in_camera.z() < kMinCornerDepthM) return std::nullopt;
    const double u = camera.fx_px * in_camera.x() / in_camera.z() + camera.cx_px;
    const double v = camera.fy_px * in_camera.y() / in_camera.z() + camera.cy_px;
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
    v_min = std::min(v_min, v);
    v_max = std::max(v_max, v);
  }
  u_min = std::max(u_min, 0.0);
  v_min = std::max(v_min, 0.0);
  u_max = std::min(u_max, static_cast<double>(camera.width_px));
  v_max = std::min(v_max, static_cast<double>(camera.height_px));
  if (u_min >= u_max || v_min >= v_max) return std::nullopt;

  TrackObservation track;
  track.track_id = track_id;
  track.confidence = confidence;
  track.x_min = static_cast<float>(u_min);
  track.y_min = static_cast<float>(v_min);
  track.x_max = static_cast<float>(u_max);
  track.y_max = static_cast<float>(v_max);
  std::uniform_real_distribution<double> pick_u(u_min, u_max);
  std::uniform_real_distribution<double> pick_v(v_min, v_max);
  std::normal_distribution<double> noise(0.0, noise_stddev_m);
  const Eigen::Vector3d origin = world_from_camera.translation();
  for (int attempt = 0;
       attempt < point_count * kAttemptsPerPoint && static_cast<int>(track.points_camera.size()) < point_count;
       ++attempt) {
    const Eigen::Vector3d ray_camera((pick_u(*rng) - camera.cx_px) / camera.fx_px,
                                     (pick_v(*rng) - camera.cy_px) / camera.fy_px, 1.0);
    const Eigen::Vector3d ray_world = world_from_camera.linear() * ray_camera;
    double nearest = kNoHit;
    int nearest_box = -1;
    for (size_t i = 0; i < boxes.size(); ++i) {
      const double t = RayHit(boxes[i], origin, ray_world);
      if (t < nearest) {
        nearest = t;
        nearest_box = static_cast<int>(i);
      }
    }
    if (nearest_box != target) continue;
    const Eigen::Vector3d point = nearest * ray_camera + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng));
    track.points_camera.push_back(point.cast<float>());
  }
  if (track.points_camera.empty()) return std::nullopt;
  return track;
}

std::vector<Eigen::Vector3f> SplatAsDepthPixels(const std::vector<Eigen::Vector3f>& points_camera,
                                                const SyntheticCamera& camera, double inflation_gain_px_m,
                                                int max_radius_px) {
  const int width = camera.width_px;
  const int height = camera.height_px;
  std::vector<float> depth_m(static_cast<size_t>(width) * height, std::numeric_limits<float>::infinity());
  for (const Eigen::Vector3f& point : points_camera) {
    if (!(point.z() > 0.0f)) continue;
    const int u = static_cast<int>(std::lround(camera.fx_px * point.x() / point.z() + camera.cx_px));
    const int v = static_cast<int>(std::lround(camera.fy_px * point.y() / point.z() + camera.cy_px));
    const int radius =
        std::min(max_radius_px, static_cast<int>(std::lround(inflation_gain_px_m / static_cast<double>(point.z()))));
    for (int row = std::max(0, v - radius); row <= std::min(height - 1, v + radius); ++row) {
      for (int column = std::max(0, u - radius); column <= std::min(width - 1, u + radius); ++column) {
        float& pixel = depth_m[static_cast<size_t>(row) * width + column];
        pixel = std::min(pixel, point.z());
      }
    }
  }
  std::vector<Eigen::Vector3f> pixels;
  for (int row = 0; row < height; ++row) {
    for (int column = 0; column < width; ++column) {
      const float z = depth_m[static_cast<size_t>(row) * width + column];
      if (!std::isfinite(z)) continue;
      pixels.emplace_back(static_cast<float>((column - camera.cx_px) * z / camera.fx_px),
                          static_cast<float>((row - camera.cy_px) * z / camera.fy_px), z);
    }
  }
  return pixels;
}

}  // namespace rackscan::mapping::testing
