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

// Centroid and principal-axis yaw (modulo pi) of the points; identity for an empty set.
Pose2 CentroidAndPrincipalAxis(const std::vector<Eigen::Vector2d>& points_map);

// Keeps at most `max_points` of `points`, evenly spread over the sequence (deterministic).
void ThinPoints(int max_points, std::vector<Eigen::Vector2d>* points);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_VEHICLE_FITTER_H_
