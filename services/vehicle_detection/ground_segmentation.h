#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_GROUND_SEGMENTATION_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_GROUND_SEGMENTATION_H_

// Ground segmentation for sloped or uneven floors, after Himmelsbach et al., "Fast segmentation of 3D point
// clouds for ground vehicles" (IV 2010): the xy plane around the vehicle origin is cut into a polar grid of
// sectors x radial cells. Each cell's lowest point is its prototype. Walking outwards along a sector, a
// prototype is accepted as ground when
//   - it lies within `initial_ground_tolerance_m` of the expected floor height (first ground cell), or
//   - the slope from the last ground prototype is at most `max_slope` and it lies at most
//     `max_step_m` + `max_slope` x `cell_length_m` above the local ground line (a least-squares line through the last `fit_window_cells` ground prototypes,
//     its slope clamped to `max_slope`), extrapolated to the cell.
// A cell whose prototype is rejected (its lowest point is on an object) takes the extrapolated ground height.
// Points up to `ground_height_threshold_m` above their cell's ground height are ground; points more than
// `max_obstacle_height_m` above it are ignored (ceilings, overhanging racks); the rest are obstacles.
// Slopes and ramps follow the ground line; steps taller than `max_step_m` become obstacles.

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/point_cloud.h"
#include "services/vehicle_detection/options.h"

namespace rackscan::vehicle_detection {

enum class PointLabel : uint8_t {
  kIgnored = 0,  // Out of range, or above the obstacle height band.
  kGround = 1,
  kObstacle = 2,
};

struct GroundSegmentation {
  std::vector<PointLabel> labels;  // One per input point.
  std::vector<float> range_m;      // Per point: distance from the vehicle origin in the xy plane.
  std::vector<float> azimuth_rad;  // Per point: FastAtan2(y, x) in (-pi, pi], vehicle frame.
  std::vector<float> height_above_ground_m;  // Per point: z minus the local ground height.
  std::vector<int32_t> cell_of_point;        // Per point: its polar grid cell (sector x cells + cell), or -1.
  std::vector<float> ground_z_m;             // Per polar grid cell: the ground height.
  int num_ground = 0;
  int num_obstacle = 0;
};

// atan2(y, x) in (-pi, pi] to within 2e-5 rad (a minimax polynomial); about 5x faster than std::atan2.
float FastAtan2(float y, float x);

// Labels every point of `cloud` (vehicle frame, z up, floor near `options.ground_z_at_origin_m`).
// The caller validates the cloud (finite coordinates); INVALID_ARGUMENT only for non-finite points.
// Thread-compatible: no shared state.
absl::StatusOr<GroundSegmentation> SegmentGround(const PointCloud& cloud, const GroundSegmentationOptions& options);
// The same into `*result`, whose buffers are reused: a caller segmenting scan after scan allocates (and
// page-faults) nothing after the first. On error `*result` is unspecified.
absl::Status SegmentGround(const PointCloud& cloud, const GroundSegmentationOptions& options,
                           GroundSegmentation* result);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_GROUND_SEGMENTATION_H_
