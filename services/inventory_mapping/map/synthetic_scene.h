#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_SYNTHETIC_SCENE_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_SYNTHETIC_SCENE_H_

// A tiny ray-cast stand-in for camera + lidar + tracker, for the map creator's tests and benchmark only:
// boxes as cuboids in the world, a pinhole camera, and "lidar points inside the 2D box" as ray hits on the
// box's visible faces (occlusion by other boxes included), with seeded Gaussian noise.

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "services/inventory_mapping/map/map_creator.h"

namespace rackscan::mapping::testing {

struct SyntheticCamera {
  double fx_px = 400.0;
  double fy_px = 400.0;
  double cx_px = 320.0;
  double cy_px = 240.0;
  int width_px = 640;
  int height_px = 480;
};

// A camera at `position_m` (world, z up) looking horizontally along `yaw_rad`, OpenCV axes.
Rigid3 LookingCameraPose(const Eigen::Vector3d& position_m, double yaw_rad);

// A frame of `vehicle_id` whose vehicle sits under the camera (same floor position and yaw), no tracks.
FrameObservation MakeFrame(const std::string& vehicle_id, int64_t stamp_ns, const Rigid3& world_from_camera,
                           const SyntheticCamera& camera);

// The observation of boxes[target] from the camera: the 2D box is the projection of the box's corners clipped
// to the image, the points are up to `point_count` ray hits on the target (rays blocked by other boxes are
// lost), noise `noise_stddev_m` per coordinate. nullopt when the box is behind the camera, off the image or
// hidden.
std::optional<TrackObservation> ObserveBox(const std::vector<Cuboid>& boxes, int target,
                                           const Rigid3& world_from_camera, const SyntheticCamera& camera,
                                           int64_t track_id, float confidence, int point_count, double noise_stddev_m,
                                           std::mt19937* rng);

// What a depth crop back-projects for the lidar points `points_camera` (camera frame, OpenCV axes, in front of
// the camera): each point covers a square of radius round(inflation_gain_px_m / z) pixels (at most
// max_radius_px) on the image, the nearest depth winning each pixel, as LidarDepthProjector splats returns,
// and every covered pixel becomes the point on its ray at its depth, as BackProjectToCamera does. So each
// return comes back as a small patch of points one pixel apart.
std::vector<Eigen::Vector3f> SplatAsDepthPixels(const std::vector<Eigen::Vector3f>& points_camera,
                                                const SyntheticCamera& camera, double inflation_gain_px_m,
                                                int max_radius_px);

}  // namespace rackscan::mapping::testing

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_SYNTHETIC_SCENE_H_
