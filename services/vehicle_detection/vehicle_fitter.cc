#include "services/vehicle_detection/vehicle_fitter.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "services/vehicle_detection/scaling_series.h"

namespace rackscan::vehicle_detection {

VehicleFitter::VehicleFitter(VirtualScanType type, const MeasurementModelOptions& model_options,
                             const ScalingSeriesOptions& series_options)
    : model_(CreateMeasurementModel(type, model_options)), series_options_(series_options) {}

VehicleFit VehicleFitter::Fit(const ScanEvidence& evidence, const Pose2& center, const Eigen::Vector3d& half_extent,
                              uint64_t seed, int num_stages, int particles_per_stage,
                              int first_stage_multiplier) const {
  auto score = [&](const Eigen::Vector3d& state) {
    return model_->LogLikelihood(Pose2{state.x(), state.y(), state.z()}, evidence);
  };
  const ScalingSeriesResult best =
      MaximizeByScalingSeries(score, Eigen::Vector3d(center.x_m, center.y_m, center.yaw_rad), half_extent,
                              series_options_, seed, num_stages, particles_per_stage, first_stage_multiplier);
  VehicleFit fit;
  fit.pose_map = Pose2{best.best.x(), best.best.y(), WrapAngleRad(best.best.z())};
  fit.log_likelihood = best.best_log_likelihood;
  fit.support_points = model_->SupportPoints(fit.pose_map, evidence);
  fit.evaluations = best.evaluations;
  return fit;
}

VehicleFit VehicleFitter::FitCluster(const ScanEvidence& evidence,
                                     const std::vector<Eigen::Vector2d>& cluster_points_map, uint64_t seed) const {
  constexpr double kSearchMarginM = 0.5;
  const Pose2 axis = CentroidAndPrincipalAxis(cluster_points_map);
  const auto& o = model_->options();
  const Eigen::Vector2d centroid(axis.x_m, axis.y_m);
  const Eigen::Vector2d offset = centroid - evidence.viewpoint_map_m;
  const Eigen::Vector2d away = offset.norm() > 0.0 ? Eigen::Vector2d(offset.normalized()) : Eigen::Vector2d::Zero();
  const Eigen::Vector2d start = centroid + 0.5 * std::min(o.length_m, o.width_m) * away;
  const double half = 0.5 * std::max(o.length_m, o.width_m) + kSearchMarginM;
  return Fit(evidence, Pose2{start.x(), start.y(), axis.yaw_rad}, Eigen::Vector3d(half, half, 0.5 * M_PI), seed);
}

Pose2 CentroidAndPrincipalAxis(const std::vector<Eigen::Vector2d>& points_map) {
  if (points_map.empty()) return Pose2{};
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points_map) mean += p;
  mean /= static_cast<double>(points_map.size());
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  for (const auto& p : points_map) covariance += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(covariance);
  const Eigen::Vector2d axis = solver.eigenvectors().col(1);  // Largest eigenvalue.
  return Pose2{mean.x(), mean.y(), std::atan2(axis.y(), axis.x())};
}

void ThinPoints(int max_points, std::vector<Eigen::Vector2d>* points) {
  const int n = static_cast<int>(points->size());
  if (max_points <= 0 || n <= max_points) return;
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(max_points);
  for (int k = 0; k < max_points; ++k) {
    kept.push_back((*points)[static_cast<size_t>(static_cast<int64_t>(k) * n / max_points)]);
  }
  points->swap(kept);
}

}  // namespace rackscan::vehicle_detection
