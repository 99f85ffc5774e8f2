#include "services/vehicle_detection/vehicle_fitter.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "services/vehicle_detection/scan_differencing.h"
#include "services/vehicle_detection/scaling_series.h"

namespace rackscan::vehicle_detection {
namespace {

// CentreOfFeasibleSlide: floor seen free up to this height rules a slide out, metres. The simulated trucks'
// bodies stand 0.77 m (tugger), 0.9 m (cart) and 1 m (forklift chassis) high.
constexpr double kSlideBodyHeightM = 0.5;
// The slide is searched in steps of this, metres.
constexpr double kSlideStepM = 0.1;
// The leading edge is tested at this many points across the rectangle's width.
constexpr int kSlideEdgeSamples = 5;

}  // namespace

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

Pose2 CentreOfFeasibleSlide(const Pose2& fitted_map, const std::vector<Eigen::Vector2d>& points_map,
                            const VirtualScan& scan, const Pose2& map_from_vehicle,
                            const MeasurementModelOptions& model, const DifferencingOptions& differencing) {
  const double half_length = 0.5 * model.length_m;
  const double half_width = 0.5 * model.width_m;
  const Eigen::Vector2d centre(fitted_map.x_m, fitted_map.y_m);
  const Eigen::Vector2d along(std::cos(fitted_map.yaw_rad), std::sin(fitted_map.yaw_rad));
  const Eigen::Vector2d across(-along.y(), along.x());
  // The points on the rectangle, as offsets along its length axis.
  double lowest = std::numeric_limits<double>::infinity();
  double highest = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& p : points_map) {
    const Eigen::Vector2d d = p - centre;
    if (std::abs(d.dot(along)) > half_length + model.surface_thickness_m ||
        std::abs(d.dot(across)) > half_width + model.surface_thickness_m) {
      continue;
    }
    lowest = std::min(lowest, d.dot(along));
    highest = std::max(highest, d.dot(along));
  }
  if (!(highest >= lowest)) return fitted_map;
  const Pose2 vehicle_from_map = map_from_vehicle.Inverse();
  auto edge_on_free_floor = [&](double offset_m) {
    for (int k = 0; k < kSlideEdgeSamples; ++k) {
      const double w = -half_width + 2.0 * half_width * k / (kSlideEdgeSamples - 1);
      const Eigen::Vector2d sample = centre + offset_m * along + w * across;
      if (IsObservedFreeAtHeight(scan, vehicle_from_map.Apply(sample), kSlideBodyHeightM, differencing)) {
        return true;
      }
    }
    return false;
  };
  // How far the rectangle slides in `direction` (+1 along, -1 against) before its leading edge reaches free
  // floor or its trailing end would pass `limit_m` (the far end must stay beyond the highest point backward,
  // the near end before the lowest forward).
  auto slide = [&](double direction, double limit_m) {
    double slid_m = 0.0;
    while (slid_m + kSlideStepM <= limit_m && !edge_on_free_floor(direction * (slid_m + kSlideStepM + half_length))) {
      slid_m += kSlideStepM;
    }
    return slid_m;
  };
  const double backward_m = slide(-1.0, half_length - highest);
  const double forward_m = slide(1.0, half_length + lowest);
  const Eigen::Vector2d moved = centre + 0.5 * (forward_m - backward_m) * along;
  return Pose2{moved.x(), moved.y(), fitted_map.yaw_rad};
}

Eigen::Matrix2d FittedCentreCovariance(const Pose2& fitted_map, const std::vector<Eigen::Vector2d>& points_map,
                                       const MeasurementModelOptions& model, double position_sigma_m) {
  const Eigen::Vector2d centre(fitted_map.x_m, fitted_map.y_m);
  const Eigen::Vector2d along(std::cos(fitted_map.yaw_rad), std::sin(fitted_map.yaw_rad));
  const Eigen::Vector2d across(-along.y(), along.x());
  const double reach_along_m = 0.5 * model.length_m + model.surface_thickness_m;
  const double reach_across_m = 0.5 * model.width_m + model.surface_thickness_m;
  Eigen::Vector2d lowest = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d highest = -lowest;
  for (const Eigen::Vector2d& p : points_map) {
    const Eigen::Vector2d offset((p - centre).dot(along), (p - centre).dot(across));
    if (std::abs(offset.x()) > reach_along_m || std::abs(offset.y()) > reach_across_m) continue;
    lowest = lowest.cwiseMin(offset);
    highest = highest.cwiseMax(offset);
  }
  // With no point on the rectangle the span is nil and the slack the whole side.
  const Eigen::Vector2d span = (highest - lowest).cwiseMax(0.0);
  const Eigen::Vector2d slack =
      (Eigen::Vector2d(model.length_m, model.width_m) - span).cwiseMax(0.0);
  const double floor_variance = position_sigma_m * position_sigma_m;
  // A uniform distribution of width s has variance s^2 / 12.
  const Eigen::Vector2d variance = slack.cwiseProduct(slack) / 12.0 + Eigen::Vector2d::Constant(floor_variance);
  Eigen::Matrix2d rotation;
  rotation.col(0) = along;
  rotation.col(1) = across;
  return rotation * variance.asDiagonal() * rotation.transpose();
}

}  // namespace rackscan::vehicle_detection
