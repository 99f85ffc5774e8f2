#ifndef RACKSCAN_SERVICES_NAVIGATION_EGO_IMAGE_H_
#define RACKSCAN_SERVICES_NAVIGATION_EGO_IMAGE_H_

// The ego image of the inventory paper (III.C, Fig. 3), the only input of the exploration policy: three
// channels, vehicle-centred and rotated with the vehicle.
//   channel 0 (kObstacles):   obstacles, the lidar cloud projected to the floor plane (or, in training, the
//                             obstacle map drawn straight in);
//   channel 1 (kExploreAreas): areas to explore, the uncertain areas from inventory mapping;
//   channel 2 (kTrajectory):  the past trajectory, the last positions of the vehicle.
// Geometry: size x size pixels of metres_per_pixel; the vehicle reference point is at the centre pixel,
// its heading (+x of base_link) points to row 0 (up), its left (+y) to column 0. Values are 0 or 1.
// Defaults: 64 x 64 pixels of 0.25 m, i.e. 16 m x 16 m around the vehicle.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"

namespace rackscan::navigation {

struct EgoImageOptions {
  int size_px = 64;
  double metres_per_pixel = 0.25;
  // Lidar points between these heights (base_link z, metres) are obstacles; lower is floor, higher is overhead.
  double obstacle_min_height_m = 0.15;
  double obstacle_max_height_m = 2.3;
};

class EgoImage {
 public:
  static constexpr int kObstacles = 0;
  static constexpr int kExploreAreas = 1;
  static constexpr int kTrajectory = 2;
  static constexpr int kChannels = 3;

  EgoImage(const EgoImageOptions& options, const Pose2& vehicle_pose);

  const EgoImageOptions& options() const { return options_; }
  const Pose2& vehicle_pose() const { return vehicle_pose_; }
  // Channel-major (C, H, W) floats, the layout a convolutional policy takes.
  const std::vector<float>& data() const { return data_; }
  float at(int channel, int row, int column) const;

  // Pixel of a point given in the world frame; false when it falls outside the image.
  bool WorldToPixel(const Eigen::Vector2d& world, int* row, int* column) const;
  // Pixel of a point given in the vehicle frame (x forward, y left).
  bool VehicleToPixel(const Eigen::Vector2d& vehicle, int* row, int* column) const;
  // World position of a pixel centre.
  Eigen::Vector2d PixelToWorld(int row, int column) const;

  void Set(int channel, int row, int column);
  // Marks the pixel of every world point in the channel.
  void DrawWorldPoints(int channel, const std::vector<Eigen::Vector2d>& points_world);
  // Marks every pixel whose centre lies inside the oriented rectangle (world frame, full extents).
  void DrawWorldRectangle(int channel, const Eigen::Vector2d& center, double length_m, double width_m,
                          double yaw_rad);
  // Marks the pixels along the polyline through the world positions.
  void DrawWorldPolyline(int channel, const std::vector<Eigen::Vector2d>& points_world);

 private:
  EgoImageOptions options_;
  Pose2 vehicle_pose_;
  Pose2 vehicle_from_world_;
  std::vector<float> data_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EGO_IMAGE_H_
