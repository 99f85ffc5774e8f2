#include "services/vehicle_detection/scaling_series.h"

#include <cmath>

#include "gtest/gtest.h"

namespace rackscan::vehicle_detection {
namespace {

TEST(ScalingSeriesTest, FindsANarrowPeakFromAWideStart) {
  const Eigen::Vector3d peak(1.3, -0.7, 0.4);
  auto log_likelihood = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d d = (x - peak).cwiseQuotient(Eigen::Vector3d(0.05, 0.05, 0.02));
    return 40.0 * std::exp(-0.5 * d.squaredNorm());
  };
  ScalingSeriesOptions options;
  const ScalingSeriesResult result = MaximizeByScalingSeries(
      log_likelihood, Eigen::Vector3d::Zero(), Eigen::Vector3d(2.0, 2.0, 1.5), options, /*seed=*/5);
  EXPECT_LT((result.best - peak).head<2>().norm(), 0.02);
  EXPECT_NEAR(result.best.z(), peak.z(), 0.01);
  EXPECT_EQ(result.evaluations,
            1 + options.particles_per_stage * (options.first_stage_multiplier + options.num_stages - 1));
}

TEST(ScalingSeriesTest, IsDeterministicForASeed) {
  auto log_likelihood = [](const Eigen::Vector3d& x) { return -x.squaredNorm(); };
  ScalingSeriesOptions options;
  const auto a = MaximizeByScalingSeries(log_likelihood, Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(2, 2, 2), options, 9);
  const auto b = MaximizeByScalingSeries(log_likelihood, Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(2, 2, 2), options, 9);
  EXPECT_EQ(a.best, b.best);
  EXPECT_LT(a.best.norm(), 0.05);
}

TEST(ScalingSeriesTest, SkipsImpossibleRegions) {
  auto log_likelihood = [](const Eigen::Vector3d& x) { return x.x() < 0.0 ? -1e30 : -std::abs(x.x() - 0.5); };
  const auto result = MaximizeByScalingSeries(log_likelihood, Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 1),
                                              ScalingSeriesOptions(), 2);
  EXPECT_NEAR(result.best.x(), 0.5, 0.02);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
