#include "services/vehicle_detection/constant_velocity_filter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace rackscan::vehicle_detection {
namespace {

constexpr double kScanIntervalS = 0.1;

TEST(ConstantVelocityFilterTest, PredictMovesTheStateAlongItsVelocity) {
  ConstantVelocityFilter filter(Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(0.5, -1.0), 0.1, 0.2);
  const double position_variance_before = filter.covariance()(0, 0);
  filter.Predict(2.0, ConstantVelocityNoise());
  EXPECT_NEAR(filter.position().x(), 2.0, 1e-12);
  EXPECT_NEAR(filter.position().y(), 0.0, 1e-12);
  EXPECT_NEAR(filter.velocity().x(), 0.5, 1e-12);
  EXPECT_GT(filter.covariance()(0, 0), position_variance_before);
}

// Noisy centres of a vehicle at 1 m/s: the filtered velocity is several times closer to the truth than the raw
// scan-to-scan differences a tracker would otherwise use.
TEST(ConstantVelocityFilterTest, FilteredVelocityBeatsRawDifferencesOnNoisyPositions) {
  std::mt19937_64 rng(20261217);
  const ConstantVelocityNoise noise{0.15, 1.0};
  std::normal_distribution<double> position_error(0.0, noise.position_m);
  const Eigen::Vector2d velocity(1.0, 0.3);
  Eigen::Vector2d previous(0.0, 0.0);
  ConstantVelocityFilter filter(previous, Eigen::Vector2d(0.6, 0.0), noise.position_m, 0.5);
  double raw_squared = 0.0;
  double filtered_squared = 0.0;
  int samples = 0;
  for (int scan = 1; scan <= 200; ++scan) {
    const Eigen::Vector2d truth = velocity * (scan * kScanIntervalS);
    const Eigen::Vector2d measured = truth + Eigen::Vector2d(position_error(rng), position_error(rng));
    filter.Predict(kScanIntervalS, noise);
    filter.Update(measured, noise);
    if (scan > 20) {
      raw_squared += ((measured - previous) / kScanIntervalS - velocity).squaredNorm();
      filtered_squared += (filter.velocity() - velocity).squaredNorm();
      ++samples;
    }
    previous = measured;
  }
  const double raw_rmse = std::sqrt(raw_squared / samples);
  const double filtered_rmse = std::sqrt(filtered_squared / samples);
  EXPECT_GT(raw_rmse, 2.0);  // 0.15 m twice over 0.1 s: about 3 m/s
  EXPECT_LT(filtered_rmse, 0.5);
  EXPECT_LT(filtered_rmse, raw_rmse / 5.0);
}

TEST(ConstantVelocityFilterTest, FollowsAChangeOfVelocity) {
  const ConstantVelocityNoise noise{0.05, 2.0};
  ConstantVelocityFilter filter(Eigen::Vector2d::Zero(), Eigen::Vector2d(1.0, 0.0), noise.position_m, 0.2);
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  for (int scan = 0; scan < 50; ++scan) {
    position += Eigen::Vector2d(0.0, 1.0) * kScanIntervalS;  // turned: now 1 m/s along +y
    filter.Predict(kScanIntervalS, noise);
    filter.Update(position, noise);
  }
  EXPECT_NEAR(filter.velocity().x(), 0.0, 0.05);
  EXPECT_NEAR(filter.velocity().y(), 1.0, 0.05);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
