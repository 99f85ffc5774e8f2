#ifndef RACKSCAN_SERVICES_NAVIGATION_OBSTACLE_MEMORY_H_
#define RACKSCAN_SERVICES_NAVIGATION_OBSTACLE_MEMORY_H_

// The obstacles near a vehicle, remembered from scan to scan, so that what its lidars cannot see now still
// counts. The AGV's lidars sit 2.05 m high with a vertical field of view of +-22.5 degrees: a 0.5 m pallet
// vanishes from the scan once it is nearer than about 3.7 m, just when it matters for steering and stopping.
// The exploration policy was trained on ego images that show every obstacle around the vehicle
// (explore/training_env.h), which a single scan never gives.
//
// Rule, per scan: every obstacle point marks its floor cell, with the highest obstacle height this scan saw
// there.
// A remembered cell that the lidars should see now (its top inside some lidar's vertical field of view and
// range) but that no point of this scan hit, in the cell or next to it, is forgotten: it was a vehicle that
// drove on, or it is hidden now (as in a single scan). A cell that no lidar can see (under the lowest beams,
// close to the vehicle) is kept. Cells farther than max_range_m from the vehicle are forgotten.
//
// Units: metres and radians; cells in the world frame, points in base_link (x forward, z up from the floor).
// Thread-compatible.

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "common/geometry.h"
#include "common/point_cloud.h"

namespace rackscan::navigation {

struct LidarMount {
  Eigen::Vector3d position_base_m = Eigen::Vector3d::Zero();
};

struct ObstacleMemoryOptions {
  double cell_size_m = 0.1;
  double max_range_m = 12.0;  // from the vehicle's reference point; beyond it cells are forgotten
  // Points between these heights (base_link z) are obstacles.
  double min_height_m = 0.15;
  double max_height_m = 2.3;
  // The lidars: the simulator's rig (services/simulator/lidar.cc, DefaultAgvLidarRig), each 360 degrees wide.
  std::vector<LidarMount> lidars = {LidarMount{Eigen::Vector3d(1.45, 0.0, 2.05)},
                                    LidarMount{Eigen::Vector3d(-0.65, 0.0, 2.05)}};
  double lidar_half_vertical_fov_rad = 22.5 * 3.14159265358979323846 / 180.0;
  double lidar_min_range_m = 0.3;
  // The vehicle's own body, which hides from each lidar what lies low on the other side of it: the box in
  // base_link (the simulator's AgvBodyOptions: 2.0 x 1.0 x 1.9 m, centre 0.4 m ahead).
  Eigen::Vector3d body_min_base_m = Eigen::Vector3d(-0.6, -0.5, 0.0);
  Eigen::Vector3d body_max_base_m = Eigen::Vector3d(1.4, 0.5, 1.9);
};

// INVALID_ARGUMENT naming the field for a non-positive cell or range, an empty or inverted height band, no
// lidar, or a field of view outside (0, pi/2).
absl::Status ValidateObstacleMemoryOptions(const ObstacleMemoryOptions& options);

// The obstacle points of one scan thinned to one per cell (base_link): within max_range_m in x and y, points
// between the heights only. The ego image and the safety corridor need occupancy, not density.
std::vector<Eigen::Vector3f> ThinObstaclePoints(const PointCloud& cloud_base_link, const ObstacleMemoryOptions& options);

class ObstacleMemory {
 public:
  // The options must be valid (ValidateObstacleMemoryOptions).
  explicit ObstacleMemory(const ObstacleMemoryOptions& options);

  // Folds in one scan's obstacle points (base_link) taken at world_from_vehicle, by the rule above.
  void Integrate(const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& points_vehicle);
  // Every remembered cell as a point in the frame of world_from_vehicle: the highest point of the scan that
  // last hit the cell.
  std::vector<Eigen::Vector3f> PointsInVehicleFrame(const Pose2& world_from_vehicle) const;

  size_t cells() const { return cells_.size(); }
  void Clear() { cells_.clear(); }

 private:
  using CellKey = int64_t;
  struct Cell {
    Eigen::Vector2d world_xy = Eigen::Vector2d::Zero();
    float top_m = 0.0f;
  };
  // True when some lidar would see part of an obstacle standing at `vehicle_xy` (base_link) from the
  // lowest obstacle height up to `top_m`: inside its vertical field of view and range, the line of sight to
  // the top clear of the vehicle's body.
  bool Observable(const Eigen::Vector2d& vehicle_xy, double top_m) const;

  ObstacleMemoryOptions options_;
  std::unordered_map<CellKey, Cell> cells_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_OBSTACLE_MEMORY_H_
