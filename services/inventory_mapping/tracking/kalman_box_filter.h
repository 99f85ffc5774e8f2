#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_KALMAN_BOX_FILTER_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_KALMAN_BOX_FILTER_H_

// The constant-velocity Kalman filter of ByteTrack (and SORT/DeepSORT) for an image box. The state is
// (cx, cy, a, h, vcx, vcy, va, vh): box centre in pixels, aspect ratio a = width / height (unitless), height
// in pixels, and their velocities per frame. The measurement is (cx, cy, a, h). Noise standard deviations
// are proportional to the box height, as in ByteTrack. Everything is single precision on purpose: it is
// what the reference ByteTrack implementations use, and the regression test reproduces them to 0.01 px.
//
// The paper (multimodal AGV inventory, III.D) scales the process noise Q up and the measurement noise R
// down because a moving, turning camera makes the constant-velocity model less reliable than the detector;
// both scales are options (1.0 = ByteTrack's defaults).

#include <Eigen/Core>

#include "absl/status/status.h"

namespace rackscan::tracking {

struct KalmanBoxFilterOptions {
  // Standard deviation of the position terms per unit of box height (unitless). ByteTrack: 1/20.
  float std_weight_position = 1.0f / 20.0f;
  // Standard deviation of the velocity terms per unit of box height, per frame (1/frame). ByteTrack: 1/160.
  float std_weight_velocity = 1.0f / 160.0f;
  // Multiplies the process noise covariance Q of every prediction (unitless, > 0). > 1 trusts the
  // constant-velocity model less.
  float process_noise_scale = 1.0f;
  // Multiplies the measurement noise covariance R of every update (unitless, > 0). < 1 trusts the
  // detections more.
  float measurement_noise_scale = 1.0f;
};

// INVALID_ARGUMENT naming the field when an option is not finite or not positive.
absl::Status ValidateKalmanBoxFilterOptions(const KalmanBoxFilterOptions& options);

class KalmanBoxFilter {
 public:
  using Mean = Eigen::Matrix<float, 8, 1>;
  using Covariance = Eigen::Matrix<float, 8, 8>;
  // (cx, cy, a, h): centre x and y in pixels, width / height, height in pixels.
  using Measurement = Eigen::Matrix<float, 4, 1>;

  struct State {
    Mean mean = Mean::Zero();
    Covariance covariance = Covariance::Identity();
  };

  // `options` must have passed ValidateKalmanBoxFilterOptions().
  explicit KalmanBoxFilter(const KalmanBoxFilterOptions& options);

  // A new track at `measurement` with zero velocity and ByteTrack's initial uncertainty (2x the position
  // weight and 10x the velocity weight, times the height).
  State Initiate(const Measurement& measurement) const;

  // Advances `state` by one frame with the constant-velocity model; adds Q (scaled).
  void Predict(State* state) const;

  // Corrects `state` with a measurement; R (scaled) is the measurement noise. The caller guarantees a
  // positive height in `state` (it comes from a validated box).
  void Update(const Measurement& measurement, State* state) const;

 private:
  KalmanBoxFilterOptions options_;
};

}  // namespace rackscan::tracking

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_KALMAN_BOX_FILTER_H_
