#include "services/vehicle_detection/constant_velocity_filter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace rackscan::vehicle_detection {
namespace {

constexpr double kScanIntervalS = 0.1;

Eigen::Matrix2d Isotropic(double sigma) { return Eigen::Matrix2d::Identity() * (sigma * sigma); }

TEST(ConstantVelocityFilterTest, PredictMovesTheStateAlongItsVelocity) {
  ConstantVelocityFilter filter(Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(0.5, -1.0), Isotropic(0.1), Isotropic(0.2));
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
  const ConstantVelocityNoise noise{1.0};
  const double position_sigma_m = 0.15;
  std::normal_distribution<double> position_error(0.0, position_sigma_m);
  const Eigen::Vector2d velocity(1.0, 0.3);
  Eigen::Vector2d previous(0.0, 0.0);
  ConstantVelocityFilter filter(previous, Eigen::Vector2d(0.6, 0.0), Isotropic(position_sigma_m), Isotropic(0.5));
  double raw_squared = 0.0;
  double filtered_squared = 0.0;
  int samples = 0;
  for (int scan = 1; scan <= 200; ++scan) {
    const Eigen::Vector2d truth = velocity * (scan * kScanIntervalS);
    const Eigen::Vector2d measured = truth + Eigen::Vector2d(position_error(rng), position_error(rng));
    filter.Predict(kScanIntervalS, noise);
    filter.Update(measured, Isotropic(position_sigma_m));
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
  const ConstantVelocityNoise noise{2.0};
  const double position_sigma_m = 0.05;
  ConstantVelocityFilter filter(Eigen::Vector2d::Zero(), Eigen::Vector2d(1.0, 0.0), Isotropic(position_sigma_m),
                                Isotropic(0.2));
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  for (int scan = 0; scan < 50; ++scan) {
    position += Eigen::Vector2d(0.0, 1.0) * kScanIntervalS;  // turned: now 1 m/s along +y
    filter.Predict(kScanIntervalS, noise);
    filter.Update(position, Isotropic(position_sigma_m));
  }
  EXPECT_NEAR(filter.velocity().x(), 0.0, 0.05);
  EXPECT_NEAR(filter.velocity().y(), 1.0, 0.05);
}

// A cart moving at 0.7 m/s along x under a rectangle lying along y: the fitted centre slides up to +-0.6 m along
// y from scan to scan. With that slack in the measurement covariance the filtered velocity keeps the cart's
// direction; taken as isotropic noise, the slides swing the direction by tens of degrees.
TEST(ConstantVelocityFilterTest, AMeasurementCovarianceLongAlongOneAxisKeepsTheSlideOutOfTheVelocity) {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> slide_m(-0.6, 0.6);
  std::normal_distribution<double> fit_error_m(0.0, 0.05);
  const Eigen::Vector2d velocity(0.7, 0.0);
  const ConstantVelocityNoise noise{1.0};
  Eigen::Matrix2d slack_covariance = Isotropic(0.05);
  slack_covariance(1, 1) += 1.2 * 1.2 / 12.0;
  ConstantVelocityFilter with_slack(Eigen::Vector2d::Zero(), velocity, slack_covariance, Isotropic(0.5));
  ConstantVelocityFilter isotropic(Eigen::Vector2d::Zero(), velocity, Isotropic(0.05), Isotropic(0.5));
  double worst_with_slack_rad = 0.0;
  double worst_isotropic_rad = 0.0;
  for (int scan = 1; scan <= 100; ++scan) {
    const Eigen::Vector2d measured =
        velocity * (scan * kScanIntervalS) + Eigen::Vector2d(fit_error_m(rng), slide_m(rng));
    for (ConstantVelocityFilter* filter : {&with_slack, &isotropic}) {
      filter->Predict(kScanIntervalS, noise);
      filter->Update(measured, filter == &with_slack ? slack_covariance : Isotropic(0.05));
    }
    if (scan <= 10) continue;
    worst_with_slack_rad =
        std::max(worst_with_slack_rad, std::abs(std::atan2(with_slack.velocity().y(), with_slack.velocity().x())));
    worst_isotropic_rad =
        std::max(worst_isotropic_rad, std::abs(std::atan2(isotropic.velocity().y(), isotropic.velocity().x())));
  }
  EXPECT_LT(worst_with_slack_rad, 30.0 * M_PI / 180.0);
  EXPECT_GT(worst_isotropic_rad, 45.0 * M_PI / 180.0) << "the slides alone swing an isotropic filter's direction";
}

}  // namespace
}  // namespace rackscan::vehicle_detection
