#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_FITTER_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_FITTER_H_

// Fits the fixed-size vehicle rectangle to one scan's evidence by Scaling Series importance sampling, the
// particles weighted by a VehicleMeasurementModel (Chen et al. Sec. III-C, step one).

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"
#include "services/vehicle_detection/measurement_model.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/virtual_scan.h"

namespace rackscan::vehicle_detection {

struct VehicleFit {
  Pose2 pose_map;               // Rectangle centre and yaw (x along the length; yaw is modulo pi).
  double log_likelihood = 0.0;  // Model score of the best particle.
  int support_points = 0;       // Evidence points on the rectangle (grown by half the surface thickness).
  int evaluations = 0;          // Particles evaluated.
};

class VehicleFitter {
 public:
  VehicleFitter(VirtualScanType type, const MeasurementModelOptions& model_options,
                const ScalingSeriesOptions& series_options);
  VehicleFitter(const VehicleFitter&) = delete;
  VehicleFitter& operator=(const VehicleFitter&) = delete;

  // The best rectangle within center +- half_extent (x m, y m, yaw rad). `num_stages`, `particles_per_stage`
  // and `first_stage_multiplier` override the Scaling Series options when positive. Deterministic for a
  // seed; const and thread-safe.
  VehicleFit Fit(const ScanEvidence& evidence, const Pose2& center, const Eigen::Vector3d& half_extent,
                 uint64_t seed, int num_stages = 0, int particles_per_stage = 0,
                 int first_stage_multiplier = 0) const;

  // Fits a rectangle to a cluster of points without a prior pose. The rectangle's centre lies behind the
  // visible points, so the search starts half the shorter side beyond the cluster's centroid (away from
  // evidence.viewpoint_map_m) at its principal axis, and covers +-(max(L, W)/2 + 0.5 m) in x and y and
  // +-pi/2 in yaw.
  VehicleFit FitCluster(const ScanEvidence& evidence, const std::vector<Eigen::Vector2d>& cluster_points_map,
                        uint64_t seed) const;

  const VehicleMeasurementModel& model() const { return *model_; }

 private:
  std::unique_ptr<VehicleMeasurementModel> model_;
  ScalingSeriesOptions series_options_;
};

// The fitted rectangle moved along its length axis to the middle of the positions that explain the scan as
// well (an addition to the paper). The fixed-size rectangle can slide along its axis as long as it still holds
// every point within surface_thickness_m of it and its leading edge does not cross floor the lidar saw free
// at body height (0.5 m, IsObservedFreeAtHeight). Seen whole, a vehicle's near faces and the free
// floor before them pin the rectangle and it stays put; seen as one block at one end (a tugger 3 m from the AGV
// shows only its 1.4 m cab, its 0.77 m body is under the lowest beam), the fit puts the block at the
// rectangle's near face, 1.5 m off the truth, and the middle of the slide is the estimate with the least worst
// error. `points_map` are the evidence points around the rectangle; `scan` the virtual scan taken at
// `map_from_vehicle`.
Pose2 CentreOfFeasibleSlide(const Pose2& fitted_map, const std::vector<Eigen::Vector2d>& points_map,
                            const VirtualScan& scan, const Pose2& map_from_vehicle,
                            const MeasurementModelOptions& model, const DifferencingOptions& differencing);

// The covariance of a fitted rectangle's centre taken as a position measurement, map frame: `position_sigma_m`
// on both axes, plus along each of the rectangle's axes the variance of a uniform slack, the model's side less
// the span of the points on the rectangle along that axis. A vehicle shorter than the model (a cart under the
// forklift-sized rectangle) is explained as well anywhere along that slack, so its fit slides along it from
// scan to scan; seen over its whole length, the slack is nil. `points_map` are the evidence points around the
// rectangle (those farther than surface_thickness_m outside it are ignored).
Eigen::Matrix2d FittedCentreCovariance(const Pose2& fitted_map, const std::vector<Eigen::Vector2d>& points_map,
                                       const MeasurementModelOptions& model, double position_sigma_m);

// Centroid and principal-axis yaw (modulo pi) of the points; identity for an empty set.
Pose2 CentroidAndPrincipalAxis(const std::vector<Eigen::Vector2d>& points_map);

// Keeps at most `max_points` of `points`, evenly spread over the sequence (deterministic).
void ThinPoints(int max_points, std::vector<Eigen::Vector2d>* points);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_FITTER_H_
