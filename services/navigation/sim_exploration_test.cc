// Exploration in the 3D simulator through the navigation controller, in short form.

#include "services/navigation/sim_exploration.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rackscan::navigation {
namespace {

TEST(SimExplorationTest, TheShippedPolicyDrivesAndSeesRackFacesWithoutCollisions) {
  ExplorationPolicyOptions policy;
  policy.backend = "rl";
  SimExplorationOptions options;
  options.minutes = 1.0;
  absl::StatusOr<ExplorationRunResult> result = RunSimExploration(policy, 1, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->steps, 600);
  ASSERT_EQ(result->coverage_curve.size(), 7u);
  for (size_t i = 1; i < result->coverage_curve.size(); ++i) {
    EXPECT_GE(result->coverage_curve[i], result->coverage_curve[i - 1]);
  }
  EXPECT_GT(result->face_segments, 0);
  EXPECT_GT(result->final_coverage, 0.1);
  EXPECT_EQ(result->collisions, 0);
  ASSERT_EQ(result->poses.size(), 600u);
  const double driven_m = std::hypot(result->poses.back().x_m - result->poses.front().x_m,
                                     result->poses.back().y_m - result->poses.front().y_m);
  EXPECT_GT(driven_m, 3.0);
}

TEST(SimExplorationTest, RejectsANonPositiveBudgetAndAnUnknownPolicy) {
  ExplorationPolicyOptions policy;
  policy.backend = "frontier";
  SimExplorationOptions options;
  options.minutes = 0.0;
  EXPECT_EQ(RunSimExploration(policy, 1, options).status().code(), absl::StatusCode::kInvalidArgument);
  options.minutes = 0.1;
  policy.backend = "teleport";
  EXPECT_FALSE(RunSimExploration(policy, 1, options).ok());
}

}  // namespace
}  // namespace rackscan::navigation
