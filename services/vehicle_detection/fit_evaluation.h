#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_FIT_EVALUATION_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_FIT_EVALUATION_H_

// The `rackscan-eval fit` evaluation as a library: reads a KITTI / nuScenes style point file and a box CSV,
// fits the vehicle model to the real points inside each box (grown by a margin) and scores the centre and
// yaw error. Lidar frame throughout; the lidar is the viewpoint.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/vehicle_detection/options.h"

namespace rackscan::vehicle_detection {

// Reads float32 little-endian records of `fields` (4: x, y, z, intensity; 5: plus ring) from `path`.
// INVALID_ARGUMENT for another field count, a size that is not a whole number of records, an empty file or
// non-finite coordinates; NOT_FOUND when the file cannot be opened.
absl::StatusOr<PointCloud> ReadPointFile(const std::string& path, int fields);

// Reads a CSV with the header x,y,z,length,width,height,yaw (metres, radians; z at the box centre).
// INVALID_ARGUMENT naming the line for a wrong header, a wrong column count, a non-number or a size <= 0.
absl::StatusOr<std::vector<Cuboid>> ReadBoxCsv(const std::string& path);

struct BoxFitResult {
  Cuboid truth;
  Pose2 fit;                    // Fitted centre and yaw (lidar frame).
  int points = 0;               // Obstacle points used (inside the grown box).
  double center_error_m = 0.0;  // xy distance between fitted and true centre.
  double yaw_error_deg = 0.0;   // Modulo 180 degrees (a rectangle's heading is ambiguous by pi).
  bool fitted = false;          // False when the box held too few points to fit.
};

struct FitEvaluation {
  std::vector<BoxFitResult> boxes;
  double median_center_error_m = 0.0;  // Over the fitted boxes.
  double median_yaw_error_deg = 0.0;
  int fitted_boxes = 0;
};

struct FitEvaluationOptions {
  DetectorOptions detector = RoadCarOptions();  // Vehicle size (model.length_m / width_m) and the fitter.
  double box_margin_m = 1.0;                    // Boxes grow by this in x and y to gather points.
  double sensor_height_m = 1.73;                // Lidar above the floor (KITTI), for ground segmentation.
  int min_points = 8;                           // Boxes with fewer obstacle points are not fitted.
};

// Runs the evaluation. INVALID_ARGUMENT for an empty cloud, no boxes or invalid options.
absl::StatusOr<FitEvaluation> EvaluateFits(const PointCloud& cloud_lidar, const std::vector<Cuboid>& boxes,
                                           const FitEvaluationOptions& options);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_FIT_EVALUATION_H_
