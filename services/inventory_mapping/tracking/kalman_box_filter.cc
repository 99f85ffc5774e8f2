#include "services/inventory_mapping/tracking/kalman_box_filter.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::tracking {
namespace {

// ByteTrack's fixed standard deviations of the aspect ratio (unitless) and of its velocity (1/frame).
constexpr float kAspectStd = 1e-2f;
constexpr float kAspectVelocityStd = 1e-5f;
constexpr float kAspectMeasurementStd = 1e-1f;
// Initial uncertainty multipliers of ByteTrack's initiate().
constexpr float kInitialPositionFactor = 2.0f;
constexpr float kInitialVelocityFactor = 10.0f;

absl::Status CheckPositive(const char* name, float value) {
  if (!std::isfinite(value) || value <= 0.0f) {
    return absl::InvalidArgumentError(
        absl::StrCat("KalmanBoxFilterOptions.", name, " must be a finite number > 0, got ", value));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateKalmanBoxFilterOptions(const KalmanBoxFilterOptions& options) {
  if (auto status = CheckPositive("std_weight_position", options.std_weight_position); !status.ok()) return status;
  if (auto status = CheckPositive("std_weight_velocity", options.std_weight_velocity); !status.ok()) return status;
  if (auto status = CheckPositive("process_noise_scale", options.process_noise_scale); !status.ok()) return status;
  return CheckPositive("measurement_noise_scale", options.measurement_noise_scale);
}

KalmanBoxFilter::KalmanBoxFilter(const KalmanBoxFilterOptions& options) : options_(options) {}

KalmanBoxFilter::State KalmanBoxFilter::Initiate(const Measurement& measurement) const {
  State state;
  state.mean.head<4>() = measurement;
  state.mean.tail<4>().setZero();
  const float height = measurement(3);
  const float position_std = kInitialPositionFactor * options_.std_weight_position * height;
  const float velocity_std = kInitialVelocityFactor * options_.std_weight_velocity * height;
  Mean std_dev;
  std_dev << position_std, position_std, kAspectStd, position_std, velocity_std, velocity_std, kAspectVelocityStd,
      velocity_std;
  state.covariance = std_dev.array().square().matrix().asDiagonal();
  return state;
}

void KalmanBoxFilter::Predict(State* state) const {
  const float height = state->mean(3);
  const float position_std = options_.std_weight_position * height;
  const float velocity_std = options_.std_weight_velocity * height;
  Mean std_dev;
  std_dev << position_std, position_std, kAspectStd, position_std, velocity_std, velocity_std, kAspectVelocityStd,
      velocity_std;
  const Mean process_variance = std_dev.array().square().matrix() * options_.process_noise_scale;

  // x' = F x with F = [I I; 0 I]; P' = F P F^T + Q, grouped as (F P) F^T.
  state->mean.head<4>() += state->mean.tail<4>();
  Covariance fp = state->covariance;
  fp.topRows<4>() += state->covariance.bottomRows<4>();
  Covariance fpft = fp;
  fpft.leftCols<4>() += fp.rightCols<4>();
  fpft.diagonal() += process_variance;
  state->covariance = fpft;
}

void KalmanBoxFilter::Update(const Measurement& measurement, State* state) const {
  const float height = state->mean(3);
  const float position_std = options_.std_weight_position * height;
  Eigen::Vector4f std_dev(position_std, position_std, kAspectMeasurementStd, position_std);
  const Eigen::Vector4f measurement_variance = std_dev.array().square().matrix() * options_.measurement_noise_scale;

  // H = [I 0]: the projected mean is the first half of the state, H P H^T the top-left block.
  const Eigen::Vector4f projected_mean = state->mean.head<4>();
  Eigen::Matrix4f projected_covariance = state->covariance.topLeftCorner<4, 4>();
  projected_covariance.diagonal() += measurement_variance;

  // K = P H^T S^-1, solved through the Cholesky factor of S (S is symmetric positive definite).
  const Eigen::Matrix<float, 4, 8> covariance_h_transposed = state->covariance.leftCols<4>().transpose();
  const Eigen::Matrix<float, 8, 4> kalman_gain = projected_covariance.llt().solve(covariance_h_transposed).transpose();
  const Eigen::Vector4f innovation = measurement - projected_mean;
  state->mean += kalman_gain * innovation;
  state->covariance -= kalman_gain * projected_covariance * kalman_gain.transpose();
}

}  // namespace rackscan::tracking
