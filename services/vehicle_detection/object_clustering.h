#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_OBJECT_CLUSTERING_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_OBJECT_CLUSTERING_H_

// Object clustering: the obstacle points are dropped onto a square 2D grid around the vehicle origin and the
// occupied cells are joined into 8-connected components (two cells sharing an edge or a corner belong to one
// object). With 0.25 m cells this joins points closer than 0.25 m and may join points up to 0.7 m apart;
// height is ignored, so a tall object standing over a low one becomes one object only when they touch in xy.
// Runs in O(points + occupied cells).

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/point_cloud.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/options.h"

namespace rackscan::vehicle_detection {

struct ClusteredObject {
  std::vector<int> point_indices;       // Indices into the input cloud (obstacle points only).
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();  // Vehicle frame, xy.
  Eigen::AlignedBox2d extent_m;         // Axis-aligned xy bounds, vehicle frame.
  float min_height_m = 0.0f;            // Lowest and highest point above the local ground.
  float max_height_m = 0.0f;
};

// Reusable clusterer: keeps its grid between calls so a scan costs no large allocation.
// Not thread-safe; use one instance per thread.
class ObjectClusterer {
 public:
  explicit ObjectClusterer(const ClusteringOptions& options);
  ObjectClusterer(const ObjectClusterer&) = delete;
  ObjectClusterer& operator=(const ObjectClusterer&) = delete;

  // The objects among the points labelled kObstacle in `ground` (vehicle frame). Components with fewer than
  // `min_points` points are dropped. The order of objects and of their points is deterministic (grid order
  // of first appearance) but otherwise unspecified.
  std::vector<ClusteredObject> Cluster(const PointCloud& cloud, const GroundSegmentation& ground);

 private:
  ClusteringOptions options_;
  int grid_size_ = 0;                  // Cells per side.
  std::vector<uint32_t> cell_stamp_;   // Cell belongs to the current call when equal to stamp_.
  std::vector<int32_t> cell_slot_;     // Compact index of an occupied cell.
  uint32_t stamp_ = 0;
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_OBJECT_CLUSTERING_H_
