#ifndef RACKSCAN_SERVICES_SIMULATOR_LIDAR_H_
#define RACKSCAN_SERVICES_SIMULATOR_LIDAR_H_

// Simulated spinning lidars (the paper's two Ouster OS1-64: 64 layers, 45 deg vertical FOV, 120 m range),
// ray-cast exactly against the scene with SceneRayCaster and merged into one cloud in the vehicle frame.
//
// Extrinsics (DefaultAgvLidarRig), in base_link (x forward, y left, z up, origin on the floor at the
// kinematic reference point of the bicycle model):
//   "lidar_front": (+1.45, 0, 2.05) m, yaw 0       on the front of the roof
//   "lidar_back":  (-0.65, 0, 2.05) m, yaw pi      on the back of the roof, facing backwards
// Each sensor spins a full 360 deg (column 0 along the sensor's +x, counter-clockwise); the AGV's own body
// blocks part of each sensor's view and those rays give no return (as with a real self-filter). Sensors are
// mounted upright (no roll or pitch), so each column is a vertical fan of rays.

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/simulator/ray_caster.h"
#include "services/simulator/scene.h"

namespace rackscan::sim {

struct LidarSpec {
  std::string name = "lidar_front";
  int layers = 64;
  int columns = 1024;                  // per 360 deg revolution
  double vertical_fov_deg = 45.0;      // symmetric about the horizontal: -22.5 .. +22.5 deg
  double max_range_m = 120.0;
  double min_range_m = 0.3;            // returns nearer than this are dropped
  double range_noise_stddev_m = 0.01;  // Gaussian noise along the ray
  double dropout_probability = 0.01;   // each return is lost independently with this probability
  // Mounting in base_link: translation (metres) and yaw about +z (radians).
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 2.0;
  double yaw_rad = 0.0;

  Rigid3 base_from_sensor() const;
};

struct LidarRigOptions {
  std::vector<LidarSpec> sensors;
  // Fill PointCloud::object_ids (box id / vehicle id, -1 for static structure and floor).
  bool with_object_ids = false;
};

// The paper's two-lidar rig of the AGV (see the header comment for the extrinsics).
LidarRigOptions DefaultAgvLidarRig();

// One merged scan. cloud.frame is "base_link"; cloud.rings holds the layer (0 = lowest) of each point;
// primitive_targets holds the RayHit::target of each point (for tests).
struct LidarScan {
  PointCloud cloud;
  std::vector<int32_t> primitive_targets;
  int64_t rays_cast = 0;
};

class LidarRig {
 public:
  // INVALID_ARGUMENT for no sensors, layers < 1 or > 512, columns < 1 or > 16384, FOV outside (0, 180),
  // non-positive ranges, negative noise or a dropout probability outside [0, 1].
  static absl::StatusOr<LidarRig> Create(const LidarRigOptions& options);

  const LidarRigOptions& options() const { return options_; }

  // Scans every sensor from world_from_base. `dynamic` are the moving cuboids at this instant (including the
  // ego body, whose object id `ego_object_id` marks returns that are dropped as self-hits). The noise is a
  // deterministic function of noise_seed. Not thread-safe (uses internal scratch memory).
  absl::Status Scan(const SceneRayCaster& caster, absl::Span<const ScenePrimitive> dynamic,
                    const Pose2& world_from_base, int32_t ego_object_id, uint64_t noise_seed, LidarScan* scan);

 private:
  explicit LidarRig(const LidarRigOptions& options);
  LidarRigOptions options_;
  std::vector<std::vector<double>> slopes_;  // per sensor, ascending
  std::vector<std::vector<double>> secants_;
  std::vector<std::vector<double>> inverse_slopes_;
  std::vector<std::vector<double>> cos_elevation_;
  std::vector<std::vector<double>> sin_elevation_;
  RayCastScratch scratch_;
  std::vector<RayHit> hits_;
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_LIDAR_H_
