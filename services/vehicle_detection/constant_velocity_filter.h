#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_CONSTANT_VELOCITY_FILTER_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_CONSTANT_VELOCITY_FILTER_H_

// A Kalman filter of a point moving with near-constant velocity in the plane: state (x, y, vx, vy) in metres and
// m/s, white acceleration noise, position measurements. A track's velocity is the filtered one: the raw
// scan-to-scan displacement of a fitted rectangle over 0.1 s carries the fit's position noise ten-fold, while
// the filter weighs each new position against the track's history by their covariances.

#include <Eigen/Core>

namespace rackscan::vehicle_detection {

struct ConstantVelocityNoise {
  double acceleration_mps2 = 1.0;    // standard deviation of the white acceleration, per axis
};

class ConstantVelocityFilter {
 public:
  ConstantVelocityFilter() = default;
  // Starts at `position` with `velocity`, uncertain by the given covariances (position and velocity taken as
  // uncorrelated).
  ConstantVelocityFilter(const Eigen::Vector2d& position, const Eigen::Vector2d& velocity,
                         const Eigen::Matrix2d& position_covariance, const Eigen::Matrix2d& velocity_covariance);

  // Moves the state dt_s ahead (dt_s >= 0) and grows the covariance by the acceleration noise.
  void Predict(double dt_s, const ConstantVelocityNoise& noise);
  // Folds in a measured position whose error has `measurement_covariance` (m^2).
  void Update(const Eigen::Vector2d& measured_position, const Eigen::Matrix2d& measurement_covariance);

  Eigen::Vector2d position() const { return state_.head<2>(); }
  Eigen::Vector2d velocity() const { return state_.tail<2>(); }
  const Eigen::Matrix4d& covariance() const { return covariance_; }

 private:
  Eigen::Vector4d state_ = Eigen::Vector4d::Zero();
  Eigen::Matrix4d covariance_ = Eigen::Matrix4d::Identity();
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_CONSTANT_VELOCITY_FILTER_H_
