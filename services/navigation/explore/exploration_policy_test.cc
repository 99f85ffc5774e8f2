#include "services/navigation/exploration_policy.h"

#include <filesystem>
#include <fstream>
#include <optional>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "services/navigation/explore/exploration_runner.h"
#include "services/navigation/explore/policy_network.h"
#include "services/navigation/explore/rl_policy.h"
#include "services/navigation/explore/training_env.h"

namespace rackscan::navigation {
namespace {

TEST(ExplorationPolicyTest, RlBackendLoadsTheShippedWeightsAndReturnsValidActions) {
  ASSERT_TRUE(std::filesystem::exists(DefaultPolicyPath())) << DefaultPolicyPath();
  ExplorationPolicyOptions options;
  options.backend = "rl";
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(options);
  ASSERT_TRUE(policy.ok()) << policy.status();
  EXPECT_EQ((*policy)->Name(), "rl");
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(TrainingEnvOptions());
  ASSERT_TRUE(env.ok());
  ASSERT_TRUE(env->Reset(5).ok());
  for (int i = 0; i < 20 && env->running(); ++i) {
    const EgoImage ego = env->Observe();
    ExplorationInput input;
    input.ego = &ego;
    input.pose = env->pose();
    input.speed_mps = env->speed_mps();
    absl::StatusOr<int> action = (*policy)->ChooseAction(input);
    ASSERT_TRUE(action.ok()) << action.status();
    ASSERT_GE(*action, 0);
    ASSERT_LT(*action, kinematics::kNumDiscreteActions);
    ASSERT_TRUE(env->Step(*action).ok());
  }
}

TEST(ExplorationPolicyTest, RlBackendIsReproducibleForASeed) {
  ExplorationPolicyOptions options;
  options.seed = 11;
  auto a = CreateExplorationPolicy(options);
  auto b = CreateExplorationPolicy(options);
  ASSERT_TRUE(a.ok() && b.ok());
  const EgoImage ego{EgoImageOptions(), Pose2()};
  ExplorationInput input;
  input.ego = &ego;
  for (int i = 0; i < 10; ++i) EXPECT_EQ(*(*a)->ChooseAction(input), *(*b)->ChooseAction(input));
}

// An untrained network acts about at random and soon drives into something; the shield must keep even that
// policy clear of every obstacle, with the same network and seeds.
TEST(ExplorationPolicyTest, TheShieldKeepsAnUntrainedNetworkFromColliding) {
  const std::string path = (std::filesystem::temp_directory_path() / "rackscan_untrained_policy.pt").string();
  torch::manual_seed(7);
  PolicyNet untrained;
  torch::save(untrained, path);
  ExplorationRunOptions run;
  run.minutes = 3.0;
  int collisions[2] = {0, 0};
  for (bool shield : {false, true}) {
    for (uint64_t warehouse = 2001; warehouse <= 2004; ++warehouse) {
      absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy =
          CreateRlPolicy(path, warehouse, EgoImageOptions(),
                         shield ? std::optional<ActionShieldOptions>(ActionShieldOptions{}) : std::nullopt);
      ASSERT_TRUE(policy.ok()) << policy.status();
      absl::StatusOr<ExplorationRunResult> result = RunExploration(**policy, warehouse, run);
      ASSERT_TRUE(result.ok()) << result.status();
      collisions[shield ? 1 : 0] += result->collisions;
    }
  }
  std::filesystem::remove(path);
  EXPECT_GE(collisions[0], 2) << "the unshielded control run should collide";
  EXPECT_EQ(collisions[1], 0);
}

// Until 2026-12-25 a policy file named in the options and missing fell back to the frontier policy with a
// warning, so the vehicles explored with another policy than the one chosen.
TEST(ExplorationPolicyTest, AMissingPolicyFileThatTheOptionsNameIsNotFound) {
  ExplorationPolicyOptions options;
  options.backend = "rl";
  options.policy_path = "/nonexistent/explore_policy.pt";
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(options);
  EXPECT_EQ(policy.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(policy.status().message()), ::testing::HasSubstr("/nonexistent/explore_policy.pt"));
}

TEST(ExplorationPolicyTest, MalformedPolicyFileIsInvalidArgument) {
  const std::string path = (std::filesystem::temp_directory_path() / "rackscan_bad_policy.pt").string();
  {
    std::ofstream file(path);
    file << "not a weights file";
  }
  ExplorationPolicyOptions options;
  options.policy_path = path;
  EXPECT_EQ(CreateExplorationPolicy(options).status().code(), absl::StatusCode::kInvalidArgument);
  std::filesystem::remove(path);
}

TEST(ExplorationPolicyTest, BadOptionsAndInputsAreInvalidArgument) {
  ExplorationPolicyOptions unknown;
  unknown.backend = "teleport";
  EXPECT_EQ(CreateExplorationPolicy(unknown).status().code(), absl::StatusCode::kInvalidArgument);
  ExplorationPolicyOptions small;
  small.ego.size_px = 32;
  EXPECT_EQ(CreateExplorationPolicy(small).status().code(), absl::StatusCode::kInvalidArgument);
  auto policy = CreateExplorationPolicy(ExplorationPolicyOptions());
  ASSERT_TRUE(policy.ok());
  ExplorationInput no_image;
  EXPECT_EQ((*policy)->ChooseAction(no_image).status().code(), absl::StatusCode::kInvalidArgument);
  EgoImageOptions other;
  other.size_px = 48;
  const EgoImage wrong(other, Pose2());
  ExplorationInput wrong_size;
  wrong_size.ego = &wrong;
  EXPECT_EQ((*policy)->ChooseAction(wrong_size).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::navigation
