#include "services/vehicle_detection/synthetic_scan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace rackscan::vehicle_detection::testing {
namespace {

constexpr double kNoHit = std::numeric_limits<double>::infinity();

// Nearest t >= 0 where origin + t * direction meets z = z0 + slope * (x - x0), restricted to x >= x0 when
// `beyond` is true or x < x0 otherwise.
double IntersectFloorPiece(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double z0, double x0,
                           double slope, bool beyond) {
  // origin.z + t d.z = z0 + slope (origin.x + t d.x - x0)
  const double denominator = direction.z() - slope * direction.x();
  constexpr double kParallel = 1e-12;
  if (std::abs(denominator) < kParallel) return kNoHit;
  const double t = (z0 + slope * (origin.x() - x0) - origin.z()) / denominator;
  if (t <= 0.0) return kNoHit;
  const double x = origin.x() + t * direction.x();
  if (beyond != (x >= x0)) return kNoHit;
  return t;
}

double IntersectBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, const SyntheticBox& box) {
  const double c = std::cos(box.pose_map.yaw_rad);
  const double s = std::sin(box.pose_map.yaw_rad);
  const double center_z = box.base_z_m + 0.5 * box.height_m;
  const Eigen::Vector3d relative = origin - Eigen::Vector3d(box.pose_map.x_m, box.pose_map.y_m, center_z);
  const Eigen::Vector3d o(c * relative.x() + s * relative.y(), -s * relative.x() + c * relative.y(), relative.z());
  const Eigen::Vector3d d(c * direction.x() + s * direction.y(), -s * direction.x() + c * direction.y(),
                          direction.z());
  double t_enter = 0.0;
  double t_exit = 0.0;
  if (!IntersectRayWithBox<3>(o, d, Eigen::Vector3d(0.5 * box.length_m, 0.5 * box.width_m, 0.5 * box.height_m),
                              &t_enter, &t_exit)) {
    return kNoHit;
  }
  return t_enter > 0.0 ? t_enter : kNoHit;
}

}  // namespace

PointCloud SimulateScan(const SyntheticScene& scene, const Pose2& map_from_vehicle, const std::vector<LidarSpec>& lidars,
                        uint64_t seed) {
  std::mt19937_64 rng(seed);
  PointCloud cloud;
  cloud.frame = "base_link";
  const Pose2 vehicle_from_map = map_from_vehicle.Inverse();
  const double vc = std::cos(map_from_vehicle.yaw_rad);
  const double vs = std::sin(map_from_vehicle.yaw_rad);
  for (const LidarSpec& lidar : lidars) {
    std::normal_distribution<double> noise(0.0, lidar.range_noise_m);
    const Eigen::Vector2d mount_xy = map_from_vehicle.Apply(lidar.mount_in_vehicle_m.head<2>());
    const Eigen::Vector3d origin(mount_xy.x(), mount_xy.y(), scene.floor_z_m + lidar.mount_in_vehicle_m.z());
    for (int ring = 0; ring < lidar.rings; ++ring) {
      const double elevation =
          lidar.rings > 1 ? lidar.min_elevation_rad +
                                (lidar.max_elevation_rad - lidar.min_elevation_rad) * ring / (lidar.rings - 1)
                          : lidar.min_elevation_rad;
      for (int column = 0; column < lidar.columns; ++column) {
        const double azimuth_vehicle = -M_PI + 2.0 * M_PI * (column + 0.5) / lidar.columns;
        const double cos_e = std::cos(elevation);
        const Eigen::Vector2d direction_vehicle(cos_e * std::cos(azimuth_vehicle), cos_e * std::sin(azimuth_vehicle));
        const Eigen::Vector3d direction(vc * direction_vehicle.x() - vs * direction_vehicle.y(),
                                        vs * direction_vehicle.x() + vc * direction_vehicle.y(), std::sin(elevation));
        double best = IntersectFloorPiece(origin, direction, scene.floor_z_m, scene.ramp_start_x_m, 0.0, false);
        best = std::min(best, IntersectFloorPiece(origin, direction, scene.floor_z_m, scene.ramp_start_x_m,
                                                  scene.ramp_slope, true));
        int object = -1;
        for (size_t b = 0; b < scene.boxes.size(); ++b) {
          const double t = IntersectBox(origin, direction, scene.boxes[b]);
          if (t < best) {
            best = t;
            object = static_cast<int>(b);
          }
        }
        if (!(best <= lidar.max_range_m)) continue;
        const double range = best + noise(rng);
        const Eigen::Vector3d hit = origin + range * direction;
        const Eigen::Vector2d xy = vehicle_from_map.Apply(hit.head<2>());
        CloudPoint point;
        point.x = static_cast<float>(xy.x());
        point.y = static_cast<float>(xy.y());
        point.z = static_cast<float>(hit.z() - scene.floor_z_m);
        point.intensity = 0.5f;
        cloud.points.push_back(point);
        cloud.rings.push_back(ring);
        cloud.object_ids.push_back(object);
      }
    }
  }
  return cloud;
}

}  // namespace rackscan::vehicle_detection::testing
