#include "services/vehicle_detection/constant_velocity_filter.h"

#include <Eigen/Dense>

namespace rackscan::vehicle_detection {

ConstantVelocityFilter::ConstantVelocityFilter(const Eigen::Vector2d& position, const Eigen::Vector2d& velocity,
                                               const Eigen::Matrix2d& position_covariance,
                                               const Eigen::Matrix2d& velocity_covariance) {
  state_ << position, velocity;
  covariance_.setZero();
  covariance_.topLeftCorner<2, 2>() = position_covariance;
  covariance_.bottomRightCorner<2, 2>() = velocity_covariance;
}

void ConstantVelocityFilter::Predict(double dt_s, const ConstantVelocityNoise& noise) {
  Eigen::Matrix4d transition = Eigen::Matrix4d::Identity();
  transition(0, 2) = dt_s;
  transition(1, 3) = dt_s;
  state_ = transition * state_;
  // Discrete white-acceleration noise per axis: q * [dt^4/4, dt^3/2; dt^3/2, dt^2].
  const double q = noise.acceleration_mps2 * noise.acceleration_mps2;
  const double dt2 = dt_s * dt_s;
  Eigen::Matrix4d process = Eigen::Matrix4d::Zero();
  for (int axis = 0; axis < 2; ++axis) {
    process(axis, axis) = q * dt2 * dt2 / 4.0;
    process(axis, axis + 2) = process(axis + 2, axis) = q * dt2 * dt_s / 2.0;
    process(axis + 2, axis + 2) = q * dt2;
  }
  covariance_ = transition * covariance_ * transition.transpose() + process;
}

void ConstantVelocityFilter::Update(const Eigen::Vector2d& measured_position,
                                    const Eigen::Matrix2d& measurement_covariance) {
  // H = [I 0]: the innovation covariance is the position block plus the measurement noise.
  const Eigen::Matrix2d innovation_covariance = covariance_.topLeftCorner<2, 2>() + measurement_covariance;
  const Eigen::Matrix<double, 4, 2> gain = covariance_.leftCols<2>() * innovation_covariance.inverse();
  state_ += gain * (measured_position - state_.head<2>());
  // Joseph-free form; symmetrised against rounding.
  Eigen::Matrix4d updated = covariance_ - gain * covariance_.topRows<2>();
  covariance_ = 0.5 * (updated + updated.transpose());
}

}  // namespace rackscan::vehicle_detection
