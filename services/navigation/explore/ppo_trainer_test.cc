#include "services/navigation/explore/ppo_trainer.h"

#include <fstream>

#include <gtest/gtest.h>

#include "common/testing/temp_dir.h"

namespace rackscan::navigation {
namespace {

PpoOptions TinyOptions() {
  PpoOptions options;
  options.seed = 3;
  options.num_envs = 2;
  options.rollout_steps = 16;
  options.epochs = 1;
  options.minibatch_size = 16;
  options.env.max_episode_steps = 10;
  return options;
}

TEST(PpoTrainerTest, SameSeedGivesTheSameTraining) {
  auto a = PpoTrainer::Create(TinyOptions());
  ASSERT_TRUE(a.ok()) << a.status();
  absl::StatusOr<IterationStats> sa = (*a)->RunIteration();
  ASSERT_TRUE(sa.ok()) << sa.status();
  auto b = PpoTrainer::Create(TinyOptions());
  ASSERT_TRUE(b.ok());
  absl::StatusOr<IterationStats> sb = (*b)->RunIteration();
  ASSERT_TRUE(sb.ok());
  EXPECT_EQ(sa->env_steps, 32);
  EXPECT_GE(sa->episodes, 2);  // episodes of at most 10 steps
  EXPECT_EQ(sa->episodes, sb->episodes);
  EXPECT_DOUBLE_EQ(sa->mean_episode_reward, sb->mean_episode_reward);
  EXPECT_DOUBLE_EQ(sa->policy_loss, sb->policy_loss);
}

TEST(PpoTrainerTest, ResumesFromACheckpoint) {
  const rackscan::testing::ScopedTempDir temp_dir("ppo_trainer_test");
  const std::string dir = temp_dir.path();
  auto trainer = PpoTrainer::Create(TinyOptions());
  ASSERT_TRUE(trainer.ok());
  ASSERT_TRUE((*trainer)->RunIteration().ok());
  ASSERT_TRUE((*trainer)->SaveCheckpoint(dir).ok());
  auto resumed = PpoTrainer::Create(TinyOptions());
  ASSERT_TRUE(resumed.ok());
  ASSERT_TRUE((*resumed)->LoadCheckpoint(dir).ok());
  EXPECT_EQ((*resumed)->last_stats().iteration, 1);
  EXPECT_EQ((*resumed)->last_stats().env_steps, 32);
  // The weights are the saved ones.
  auto p = (*trainer)->network()->parameters();
  auto q = (*resumed)->network()->parameters();
  ASSERT_EQ(p.size(), q.size());
  for (size_t i = 0; i < p.size(); ++i) EXPECT_TRUE(torch::equal(p[i], q[i]));
  absl::StatusOr<IterationStats> next = (*resumed)->RunIteration();
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(next->iteration, 2);
  PpoOptions other_seed = TinyOptions();
  other_seed.seed = 4;
  auto wrong = PpoTrainer::Create(other_seed);
  ASSERT_TRUE(wrong.ok());
  EXPECT_EQ((*wrong)->LoadCheckpoint(dir).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*wrong)->LoadCheckpoint(dir + "/missing").code(), absl::StatusCode::kNotFound);
}

// A further training stage (--init): another seed starts from the saved weights and trains on from them.
TEST(PpoTrainerTest, AStageStartsFromAnotherRunsWeights) {
  const rackscan::testing::ScopedTempDir dir("ppo_trainer_test");
  const std::string path = dir.File("policy.pt");
  auto first = PpoTrainer::Create(TinyOptions());
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE((*first)->RunIteration().ok());
  ASSERT_TRUE((*first)->SavePolicy(path).ok());
  PpoOptions next_stage = TinyOptions();
  next_stage.seed = 5;
  auto second = PpoTrainer::Create(next_stage);
  ASSERT_TRUE(second.ok());
  ASSERT_TRUE((*second)->LoadPolicy(path).ok());
  auto p = (*first)->network()->parameters();
  auto q = (*second)->network()->parameters();
  ASSERT_EQ(p.size(), q.size());
  for (size_t i = 0; i < p.size(); ++i) EXPECT_TRUE(torch::equal(p[i], q[i]));
  EXPECT_EQ((*second)->last_stats().iteration, 0);
  // The optimiser trains the loaded tensors: one iteration changes them.
  ASSERT_TRUE((*second)->RunIteration().ok());
  bool changed = false;
  for (size_t i = 0; i < p.size(); ++i) changed = changed || !torch::equal(p[i], (*second)->network()->parameters()[i]);
  EXPECT_TRUE(changed);
  EXPECT_EQ((*second)->LoadPolicy(path + ".missing").code(), absl::StatusCode::kNotFound);
  {
    std::ofstream garbage(path, std::ios::trunc);
    garbage << "not weights";
  }
  EXPECT_EQ((*second)->LoadPolicy(path).code(), absl::StatusCode::kInvalidArgument);
}

TEST(PpoTrainerTest, BadOptionsAreInvalidArgument) {
  PpoOptions options = TinyOptions();
  options.num_envs = 0;
  EXPECT_EQ(PpoTrainer::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = TinyOptions();
  options.gamma = 1.5;
  EXPECT_EQ(PpoTrainer::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::navigation
