#include "services/inventory_mapping/tracking/kalman_box_filter.h"

#include <limits>

#include "gtest/gtest.h"

namespace rackscan::tracking {
namespace {

const KalmanBoxFilter::Measurement kBox(320.0f, 240.0f, 0.5f, 100.0f);  // cx, cy, w/h, h

TEST(KalmanBoxFilterTest, StartsAtTheMeasurementWithZeroVelocity) {
  KalmanBoxFilter filter{KalmanBoxFilterOptions()};
  const KalmanBoxFilter::State state = filter.Initiate(kBox);
  EXPECT_TRUE(state.mean.head<4>().isApprox(kBox));
  EXPECT_TRUE(state.mean.tail<4>().isZero());
  // Initial position std = 2 * 1/20 * h = 10 px.
  EXPECT_FLOAT_EQ(state.covariance(0, 0), 100.0f);
}

TEST(KalmanBoxFilterTest, PredictionMovesTheBoxByItsVelocityAndGrowsTheUncertainty) {
  KalmanBoxFilter filter{KalmanBoxFilterOptions()};
  KalmanBoxFilter::State state = filter.Initiate(kBox);
  state.mean(4) = 3.0f;
  state.mean(5) = -2.0f;
  const float variance_before = state.covariance(0, 0);
  filter.Predict(&state);
  EXPECT_FLOAT_EQ(state.mean(0), 323.0f);
  EXPECT_FLOAT_EQ(state.mean(1), 238.0f);
  EXPECT_GT(state.covariance(0, 0), variance_before);
  EXPECT_TRUE(state.covariance.isApprox(state.covariance.transpose()));
}

TEST(KalmanBoxFilterTest, LearnsTheVelocityOfABoxMovingAtConstantSpeed) {
  KalmanBoxFilter filter{KalmanBoxFilterOptions()};
  KalmanBoxFilter::State state = filter.Initiate(kBox);
  for (int frame = 1; frame <= 30; ++frame) {
    filter.Predict(&state);
    KalmanBoxFilter::Measurement measurement = kBox;
    measurement(0) += 4.0f * frame;
    filter.Update(measurement, &state);
  }
  EXPECT_NEAR(state.mean(4), 4.0f, 0.2f);
  EXPECT_NEAR(state.mean(0), kBox(0) + 120.0f, 1.0f);
}

// The paper's tuning: a smaller R (or larger Q) makes the filter follow the detection more closely.
TEST(KalmanBoxFilterTest, ScalingTheNoiseShiftsTrustBetweenModelAndMeasurement) {
  const auto corrected_x = [](float process_scale, float measurement_scale) {
    KalmanBoxFilterOptions options;
    options.process_noise_scale = process_scale;
    options.measurement_noise_scale = measurement_scale;
    KalmanBoxFilter filter(options);
    KalmanBoxFilter::State state = filter.Initiate(kBox);
    for (int frame = 0; frame < 10; ++frame) {
      filter.Predict(&state);
      filter.Update(kBox, &state);
    }
    filter.Predict(&state);
    KalmanBoxFilter::Measurement jump = kBox;
    jump(0) += 20.0f;
    filter.Update(jump, &state);
    return state.mean(0) - kBox(0);
  };
  const float baseline = corrected_x(1.0f, 1.0f);
  EXPECT_GT(baseline, 0.0f);
  EXPECT_LT(baseline, 20.0f);
  EXPECT_GT(corrected_x(1.0f, 0.1f), baseline);
  EXPECT_GT(corrected_x(10.0f, 1.0f), baseline);
  EXPECT_LT(corrected_x(1.0f, 10.0f), baseline);
}

TEST(KalmanBoxFilterTest, RejectsNonPositiveOrNonFiniteOptions) {
  KalmanBoxFilterOptions options;
  EXPECT_TRUE(ValidateKalmanBoxFilterOptions(options).ok());
  options.process_noise_scale = -1.0f;
  EXPECT_EQ(ValidateKalmanBoxFilterOptions(options).code(), absl::StatusCode::kInvalidArgument);
  options = KalmanBoxFilterOptions();
  options.std_weight_velocity = std::numeric_limits<float>::infinity();
  EXPECT_EQ(ValidateKalmanBoxFilterOptions(options).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::tracking
