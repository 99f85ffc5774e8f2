#include "services/navigation/obstacle_memory.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

// Cell indices are packed into one key; 2^31 cells of 0.1 m reach far beyond any warehouse.
constexpr int64_t kKeyShift = 32;
constexpr int64_t kKeyMask = (int64_t{1} << kKeyShift) - 1;

int64_t PackKey(int64_t ix, int64_t iy) { return (ix << kKeyShift) | (iy & kKeyMask); }
int64_t KeyX(int64_t key) { return key >> kKeyShift; }
int64_t KeyY(int64_t key) { return static_cast<int32_t>(key & kKeyMask); }
int64_t CellKeyOf(double x_m, double y_m, double cell_size_m) {
  return PackKey(static_cast<int64_t>(std::floor(x_m / cell_size_m)), static_cast<int64_t>(std::floor(y_m / cell_size_m)));
}

// Whether the segment a-b passes through the axis-aligned box [lo, hi].
bool SegmentHitsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& lo,
                    const Eigen::Vector3d& hi) {
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  double t_enter = 0.0;
  double t_exit = 0.0;
  return IntersectRayWithBox<3>(a - center, b - a, 0.5 * (hi - lo), &t_enter, &t_exit) && t_enter <= 1.0;
}

}  // namespace

absl::Status ValidateObstacleMemoryOptions(const ObstacleMemoryOptions& options) {
  if (!(options.cell_size_m > 0.0)) return absl::InvalidArgumentError("obstacle memory: cell_size_m must be > 0");
  if (!(options.max_range_m > options.cell_size_m)) {
    return absl::InvalidArgumentError("obstacle memory: max_range_m must be larger than cell_size_m");
  }
  if (!(options.max_height_m > options.min_height_m)) {
    return absl::InvalidArgumentError("obstacle memory: max_height_m must be above min_height_m");
  }
  if (options.lidars.empty()) return absl::InvalidArgumentError("obstacle memory: no lidar mount given");
  if (!(options.lidar_half_vertical_fov_rad > 0.0 && options.lidar_half_vertical_fov_rad < M_PI / 2)) {
    return absl::InvalidArgumentError(
        absl::StrCat("obstacle memory: lidar_half_vertical_fov_rad must be in (0, pi/2), got ",
                     options.lidar_half_vertical_fov_rad));
  }
  if (options.lidar_min_range_m < 0.0) {
    return absl::InvalidArgumentError("obstacle memory: lidar_min_range_m must be >= 0");
  }
  return absl::OkStatus();
}

std::vector<Eigen::Vector3f> ThinObstaclePoints(const PointCloud& cloud_base_link, const ObstacleMemoryOptions& options) {
  std::unordered_map<int64_t, Eigen::Vector3f> cells;
  cells.reserve(cloud_base_link.points.size() / 4 + 1);
  const float range = static_cast<float>(options.max_range_m);
  const float low = static_cast<float>(options.min_height_m);
  const float high = static_cast<float>(options.max_height_m);
  for (const CloudPoint& point : cloud_base_link.points) {
    if (std::fabs(point.x) > range || std::fabs(point.y) > range) continue;
    if (point.z < low || point.z > high) continue;
    auto [it, inserted] = cells.try_emplace(CellKeyOf(point.x, point.y, options.cell_size_m), point.x, point.y, point.z);
    // The highest point of a cell stands for it: it decides how far away the lidars still see the obstacle.
    if (!inserted && point.z > it->second.z()) it->second = Eigen::Vector3f(point.x, point.y, point.z);
  }
  std::vector<Eigen::Vector3f> thinned;
  thinned.reserve(cells.size());
  for (const auto& [key, point] : cells) thinned.push_back(point);
  // The map's order depends on the hash; sorted, the same scan always gives the same list.
  std::sort(thinned.begin(), thinned.end(), [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return a.x() != b.x() ? a.x() < b.x() : (a.y() != b.y() ? a.y() < b.y() : a.z() < b.z());
  });
  return thinned;
}

ObstacleMemory::ObstacleMemory(const ObstacleMemoryOptions& options) : options_(options) {}

bool ObstacleMemory::Observable(const Eigen::Vector2d& vehicle_xy, double top_m) const {
  const double tan_fov = std::tan(options_.lidar_half_vertical_fov_rad);
  for (const LidarMount& lidar : options_.lidars) {
    const Eigen::Vector3d& origin = lidar.position_base_m;
    const double distance = (vehicle_xy - origin.head<2>()).norm();
    // The part of the obstacle's height span inside this lidar's beams at that distance.
    const double beams_low = origin.z() - distance * tan_fov;
    const double beams_high = origin.z() + distance * tan_fov;
    const double seen_high = std::min(top_m, beams_high);
    if (seen_high < std::max(options_.min_height_m, beams_low)) continue;
    const Eigen::Vector3d target(vehicle_xy.x(), vehicle_xy.y(), seen_high);
    const double range = (target - origin).norm();
    if (range < options_.lidar_min_range_m || range > options_.max_range_m) continue;
    if (SegmentHitsBox(origin, target, options_.body_min_base_m, options_.body_max_base_m)) continue;
    return true;
  }
  return false;
}

void ObstacleMemory::Integrate(const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& points_vehicle) {
  const double c = std::cos(world_from_vehicle.yaw_rad);
  const double s = std::sin(world_from_vehicle.yaw_rad);
  const Eigen::Vector2d origin(world_from_vehicle.x_m, world_from_vehicle.y_m);
  std::unordered_map<CellKey, Cell> scan;
  scan.reserve(points_vehicle.size());
  for (const Eigen::Vector3f& point : points_vehicle) {
    if (point.z() < options_.min_height_m || point.z() > options_.max_height_m) continue;
    const Eigen::Vector2d world(origin.x() + c * point.x() - s * point.y(), origin.y() + s * point.x() + c * point.y());
    auto [it, inserted] = scan.try_emplace(CellKeyOf(world.x(), world.y(), options_.cell_size_m), Cell{world, point.z()});
    if (!inserted && point.z() > it->second.top_m) it->second = Cell{world, point.z()};
  }
  const double range_sq = options_.max_range_m * options_.max_range_m;
  for (auto it = cells_.begin(); it != cells_.end();) {
    const Eigen::Vector2d offset = it->second.world_xy - origin;
    bool keep = offset.squaredNorm() <= range_sq;
    if (keep && scan.count(it->first) == 0) {
      bool neighbour_hit = false;
      const int64_t ix = KeyX(it->first);
      const int64_t iy = KeyY(it->first);
      for (int64_t dx = -1; dx <= 1 && !neighbour_hit; ++dx) {
        for (int64_t dy = -1; dy <= 1 && !neighbour_hit; ++dy) neighbour_hit = scan.count(PackKey(ix + dx, iy + dy)) > 0;
      }
      if (!neighbour_hit) {
        const Eigen::Vector2d vehicle_xy(c * offset.x() + s * offset.y(), -s * offset.x() + c * offset.y());
        keep = !Observable(vehicle_xy, it->second.top_m);
      }
    }
    it = keep ? std::next(it) : cells_.erase(it);
  }
  // What this scan saw of a cell replaces what was remembered of it.
  for (const auto& [key, cell] : scan) cells_[key] = cell;
}

std::vector<Eigen::Vector3f> ObstacleMemory::PointsInVehicleFrame(const Pose2& world_from_vehicle) const {
  const double c = std::cos(world_from_vehicle.yaw_rad);
  const double s = std::sin(world_from_vehicle.yaw_rad);
  std::vector<std::pair<CellKey, Cell>> cells(cells_.begin(), cells_.end());
  // The map's order depends on the hash; sorted by cell, the same history always gives the same list.
  std::sort(cells.begin(), cells.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3f> points;
  points.reserve(cells.size());
  for (const auto& [key, cell] : cells) {
    const Eigen::Vector2d offset = cell.world_xy - Eigen::Vector2d(world_from_vehicle.x_m, world_from_vehicle.y_m);
    points.emplace_back(static_cast<float>(c * offset.x() + s * offset.y()),
                        static_cast<float>(-s * offset.x() + c * offset.y()), cell.top_m);
  }
  return points;
}

}  // namespace rackscan::navigation
