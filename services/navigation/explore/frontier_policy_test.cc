#include "services/navigation/explore/frontier_policy.h"

#include <string>

#include <gtest/gtest.h>

#include "services/navigation/explore/exploration_runner.h"

namespace rackscan::navigation {
namespace {

// Known weakness (see README): the follower still gets caught in forward/backward cycles near walls, so the
// baseline reaches about 60-75 % of the faces, not the 90 % this test should one day require.
TEST(FrontierPolicyTest, ExploresASmallWarehouseWithoutCollisions) {
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateFrontierPolicy(FrontierPolicyOptions());
  ASSERT_TRUE(policy.ok()) << policy.status();
  ExplorationRunOptions options;
  options.env.warehouse.min_rack_rows = 2;
  options.env.warehouse.max_rack_rows = 2;
  options.env.warehouse.min_bays_per_row = 2;
  options.env.warehouse.max_bays_per_row = 2;
  options.minutes = 5.0;
  absl::StatusOr<ExplorationRunResult> result = RunExploration(**policy, 3, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->collisions, 0);
  EXPECT_GE(result->final_coverage, 0.5);
}

TEST(FrontierPolicyTest, RandomPolicyIsReproducibleForASeed) {
  std::unique_ptr<ExplorationPolicy> a = CreateRandomPolicy(9);
  std::unique_ptr<ExplorationPolicy> b = CreateRandomPolicy(9);
  const EgoImage ego{EgoImageOptions(), Pose2()};
  ExplorationInput input;
  input.ego = &ego;
  std::vector<int> first;
  for (int i = 0; i < 50; ++i) {
    absl::StatusOr<int> x = a->ChooseAction(input);
    absl::StatusOr<int> y = b->ChooseAction(input);
    ASSERT_TRUE(x.ok() && y.ok());
    EXPECT_EQ(*x, *y);
    EXPECT_GE(*x, 0);
    EXPECT_LT(*x, kinematics::kNumDiscreteActions);
    first.push_back(*x);
  }
  a->Reset();
  EXPECT_EQ(*a->ChooseAction(input), first[0]);
}

TEST(FrontierPolicyTest, MalformedInputIsInvalidArgument) {
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateFrontierPolicy(FrontierPolicyOptions());
  ASSERT_TRUE(policy.ok());
  ExplorationInput no_image;
  EXPECT_EQ((*policy)->ChooseAction(no_image).status().code(), absl::StatusCode::kInvalidArgument);
  EgoImageOptions small;
  small.size_px = 32;
  const EgoImage wrong_size(small, Pose2());
  ExplorationInput wrong;
  wrong.ego = &wrong_size;
  EXPECT_EQ((*policy)->ChooseAction(wrong).status().code(), absl::StatusCode::kInvalidArgument);
  const EgoImage ego{EgoImageOptions(), Pose2()};
  ExplorationInput nan_pose;
  nan_pose.ego = &ego;
  nan_pose.pose.x_m = std::nan("");
  EXPECT_EQ((*policy)->ChooseAction(nan_pose).status().code(), absl::StatusCode::kInvalidArgument);
  ExplorationInput mismatched_bounds;
  mismatched_bounds.ego = &ego;
  mismatched_bounds.obstacle_bounds = &wrong_size;
  const absl::StatusOr<int> refused = (*policy)->ChooseAction(mismatched_bounds);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("obstacle bounds"), std::string::npos) << refused.status();
  FrontierPolicyOptions bad;
  bad.lookahead_m = -1.0;
  EXPECT_EQ(CreateFrontierPolicy(bad).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::navigation
