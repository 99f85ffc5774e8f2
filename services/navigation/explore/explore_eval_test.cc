// The explore evaluation in short form: two unseen warehouses, three simulated minutes, the shipped rl policy,
// frontier and random.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/exploration_runner.h"
#include "services/navigation/explore/frontier_policy.h"

namespace rackscan::navigation {
namespace {

constexpr double kMinutes = 3.0;

double MeanFinalCoverage(const std::string& backend, int* collisions) {
  ExplorationPolicyOptions policy_options;
  policy_options.backend = backend;
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(policy_options);
  EXPECT_TRUE(policy.ok()) << policy.status();
  ExplorationRunOptions options;
  options.minutes = kMinutes;
  double sum = 0.0;
  for (uint64_t seed : {1, 2}) {
    absl::StatusOr<ExplorationRunResult> result = RunExploration(**policy, seed, options);
    EXPECT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->coverage_curve.size(), static_cast<size_t>(kMinutes * 60 / options.sample_period_s) + 1);
    for (size_t i = 1; i < result->coverage_curve.size(); ++i) {
      EXPECT_GE(result->coverage_curve[i], result->coverage_curve[i - 1]);
    }
    sum += result->final_coverage;
    *collisions += result->collisions;
  }
  return sum / 2.0;
}

TEST(ExploreEvalTest, FrontierCoversMoreThanRandomWithoutCollisions) {
  int frontier_collisions = 0;
  int random_collisions = 0;
  const double frontier = MeanFinalCoverage("frontier", &frontier_collisions);
  const double random = MeanFinalCoverage("random", &random_collisions);
  EXPECT_EQ(frontier_collisions, 0);
  EXPECT_GT(frontier, random);
}

// The shipped policy (with its shield) against the baseline on the same warehouses: a guard for the weights
// file. Measured when it was shipped: rl 0.917 / 0.675, frontier 0.370 / 0.537, no collisions.
TEST(ExploreEvalTest, ShippedRlPolicyCoversMoreThanFrontierWithoutCollisions) {
  int rl_collisions = 0;
  int frontier_collisions = 0;
  const double rl = MeanFinalCoverage("rl", &rl_collisions);
  const double frontier = MeanFinalCoverage("frontier", &frontier_collisions);
  EXPECT_EQ(rl_collisions, 0);
  EXPECT_GT(rl, frontier);
}

// Warehouse 3 once trapped the frontier follower in a forward-left / backward-left loop after one minute
// (coverage stuck at 0.10 for ten minutes); the stagnation check gives the goal up. Now 0.66.
TEST(ExploreEvalTest, FrontierDoesNotStallInAManoeuvreThatUndoesItself) {
  ExplorationPolicyOptions policy_options;
  policy_options.backend = "frontier";
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(policy_options);
  ASSERT_TRUE(policy.ok()) << policy.status();
  ExplorationRunOptions options;
  options.minutes = 10.0;
  absl::StatusOr<ExplorationRunResult> result = RunExploration(**policy, 3, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->collisions, 0);
  EXPECT_GE(result->final_coverage, 0.4);
  // The first loop (forward-left / backward-left) is gone for the whole first 7 minutes: never 2 simulated
  // minutes within 1 m. (After 7.7 minutes a forward / backward shuffle at a wall remains, without a
  // diagnosis yet: navigation/README.md.)
  constexpr size_t kWindowSteps = 240;
  constexpr size_t kCheckedSteps = 840;
  ASSERT_GE(result->poses.size(), kCheckedSteps + kWindowSteps);
  for (size_t i = 0; i < kCheckedSteps; i += 20) {
    double farthest_m = 0.0;
    for (size_t j = i; j < i + kWindowSteps; ++j) {
      farthest_m = std::max(farthest_m, std::hypot(result->poses[j].x_m - result->poses[i].x_m,
                                                   result->poses[j].y_m - result->poses[i].y_m));
    }
    ASSERT_GT(farthest_m, 1.0) << "stalled from step " << i;
  }
}

TEST(ExploreEvalTest, RunRejectsANonPositiveBudget) {
  std::unique_ptr<ExplorationPolicy> policy = CreateRandomPolicy(1);
  ExplorationRunOptions options;
  options.minutes = 0.0;
  EXPECT_EQ(RunExploration(*policy, 1, options).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::navigation
