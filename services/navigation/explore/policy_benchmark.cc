// Per-step cost of the exploration backends on one core (torch::set_num_threads(1)), on ego images of the 2D
// environment. The rl figure is the one the 2 ms budget of the issue applies to.

#include <optional>

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/frontier_policy.h"
#include "services/navigation/explore/rl_policy.h"
#include "services/navigation/explore/training_env.h"

namespace rackscan::navigation {
namespace {

// With `with_obstacle_bounds`, the input carries the 2D environment's obstacle bounds image, as in the 2D
// evaluation (the shield then checks that image); without, the shield checks the ego image, as in the service.
void RunPolicy(benchmark::State& state, ExplorationPolicy& policy, bool with_obstacle_bounds = false) {
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(TrainingEnvOptions());
  if (!env.ok() || !env->Reset(1).ok()) {
    state.SkipWithError("environment");
    return;
  }
  const EgoImage ego = env->Observe();
  const EgoImage obstacle_bounds = env->ObserveObstacleBounds();
  ExplorationInput input;
  input.ego = &ego;
  input.pose = env->pose();
  if (with_obstacle_bounds) input.obstacle_bounds = &obstacle_bounds;
  for (auto _ : state) {
    absl::StatusOr<int> action = policy.ChooseAction(input);
    benchmark::DoNotOptimize(action);
  }
}

// state.range(0): 1 with the action shield (the default backend), 0 the bare network, 2 the shield on the 2D
// environment's obstacle bounds image (the 2D evaluation).
void BM_RlPolicyChooseAction(benchmark::State& state) {
  torch::set_num_threads(1);
  const std::optional<ActionShieldOptions> shield =
      state.range(0) != 0 ? std::optional<ActionShieldOptions>(ActionShieldOptions{}) : std::nullopt;
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy =
      CreateRlPolicy(DefaultPolicyPath(), 1, EgoImageOptions(), shield);
  if (!policy.ok()) {
    state.SkipWithError(std::string(policy.status().message()).c_str());
    return;
  }
  RunPolicy(state, **policy, state.range(0) == 2);
}
BENCHMARK(BM_RlPolicyChooseAction)->ArgName("shield")->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_FrontierPolicyChooseAction(benchmark::State& state) {
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateFrontierPolicy(FrontierPolicyOptions());
  RunPolicy(state, **policy);
}
BENCHMARK(BM_FrontierPolicyChooseAction)->Unit(benchmark::kMillisecond);

void BM_TrainingEnvStepAndObserve(benchmark::State& state) {
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(TrainingEnvOptions());
  uint64_t seed = 1;
  (void)env->Reset(seed);
  std::vector<float> buffer(3 * 64 * 64);
  int action = 0;
  for (auto _ : state) {
    if (!env->running()) (void)env->Reset(++seed);
    absl::StatusOr<StepResult> step = env->Step(action);
    action = (action + 1) % 7;
    env->ObserveInto(buffer.data());
    benchmark::DoNotOptimize(step);
  }
}
BENCHMARK(BM_TrainingEnvStepAndObserve)->Unit(benchmark::kMicrosecond);

void BM_TrainingEnvObserveObstacleBounds(benchmark::State& state) {
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(TrainingEnvOptions());
  (void)env->Reset(1);
  for (auto _ : state) {
    const EgoImage bounds = env->ObserveObstacleBounds();
    benchmark::DoNotOptimize(bounds.data().data());
  }
}
BENCHMARK(BM_TrainingEnvObserveObstacleBounds)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rackscan::navigation
