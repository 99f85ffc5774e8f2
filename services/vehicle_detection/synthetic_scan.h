#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_SYNTHETIC_SCAN_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_SYNTHETIC_SCAN_H_

// Synthetic lidar scans for tests and benchmarks of the vehicle detector: spinning multi-ring lidars
// ray-cast against a floor (flat, optionally with a ramp) and upright boxes, with seeded Gaussian range noise.
// Not a simulator of the warehouse (that is services/simulator); just enough geometry to know the truth.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"
#include "common/point_cloud.h"

namespace rackscan::vehicle_detection::testing {

struct SyntheticBox {
  Pose2 pose_map;          // Centre in xy and yaw; x along the length.
  double length_m = 4.5;
  double width_m = 1.8;
  double height_m = 1.5;
  double base_z_m = 0.0;   // Height of the bottom face above the flat floor.
};

struct SyntheticScene {
  std::vector<SyntheticBox> boxes;
  double floor_z_m = 0.0;        // Height of the flat floor, map frame.
  double ramp_start_x_m = 1e9;   // For map x beyond this the floor rises with `ramp_slope` (dz / dx).
  double ramp_slope = 0.0;
};

struct LidarSpec {
  int rings = 64;
  int columns = 1024;
  double min_elevation_rad = -0.42;  // About -24 degrees.
  double max_elevation_rad = 0.05;
  Eigen::Vector3d mount_in_vehicle_m = Eigen::Vector3d(0.0, 0.0, 1.8);
  double max_range_m = 80.0;
  double range_noise_m = 0.01;       // Standard deviation of the Gaussian range noise.
};

// One merged scan of all `lidars` in the vehicle frame (vehicle on the flat floor at map_from_vehicle, its
// origin at floor height). object_ids holds the box index of each point, -1 for the floor; rings the ring.
PointCloud SimulateScan(const SyntheticScene& scene, const Pose2& map_from_vehicle, const std::vector<LidarSpec>& lidars,
                        uint64_t seed);

}  // namespace rackscan::vehicle_detection::testing

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_SYNTHETIC_SCAN_H_
