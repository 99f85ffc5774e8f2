#include "services/navigation/explore/exploration_runner.h"

#include <chrono>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

constexpr double kCoverage90 = 0.9;
constexpr double kCoverage95 = 0.95;

}  // namespace

void CoverageRecorder::Record(double time_s, double coverage) {
  while (next_sample_s_ <= time_s + 1e-9 && next_sample_s_ <= budget_s_ + 1e-9) {
    result_->coverage_curve.push_back(coverage);
    next_sample_s_ += sample_period_s_;
  }
  if (coverage >= kCoverage90 && !result_->time_to_90_s) result_->time_to_90_s = time_s;
  if (coverage >= kCoverage95 && !result_->time_to_95_s) result_->time_to_95_s = time_s;
}

absl::StatusOr<ExplorationRunResult> RunExploration(ExplorationPolicy& policy, uint64_t warehouse_seed,
                                                    const ExplorationRunOptions& options) {
  if (!std::isfinite(options.minutes) || options.minutes <= 0.0 || !std::isfinite(options.sample_period_s) ||
      options.sample_period_s <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("exploration run needs minutes > 0 and sample_period_s > 0, got ",
                                                   options.minutes, " and ", options.sample_period_s));
  }
  TrainingEnvOptions env_options = options.env;
  const double budget_s = options.minutes * 60.0;
  env_options.max_episode_steps = std::max(1, static_cast<int>(std::round(budget_s / env_options.control_step_s)));
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(env_options);
  if (!env.ok()) return env.status();
  if (absl::Status s = env->Reset(warehouse_seed); !s.ok()) return s;
  policy.Reset();
  ExplorationRunResult result;
  result.warehouse_seed = warehouse_seed;
  result.face_segments = static_cast<int>(env->warehouse().faces.size());
  result.uncertain_total = static_cast<int>(env->warehouse().uncertain_areas.size());
  CoverageRecorder recorder(budget_s, options.sample_period_s, &result);
  recorder.Record(0.0, env->coverage());
  double policy_ms = 0.0;
  while (env->running()) {
    const EgoImage ego = env->Observe();
    const EgoImage obstacle_bounds = env->ObserveObstacleBounds();
    ExplorationInput input;
    input.ego = &ego;
    input.obstacle_bounds = &obstacle_bounds;
    input.pose = env->pose();
    input.speed_mps = env->speed_mps();
    input.stamp_s = env->elapsed_s();
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<int> action = policy.ChooseAction(input);
    policy_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!action.ok()) return action.status();
    result.poses.push_back(input.pose);
    result.actions.push_back(*action);
    absl::StatusOr<StepResult> step = env->Step(*action);
    if (!step.ok()) return step.status();
    recorder.Record(env->elapsed_s(), env->coverage());
  }
  // After an early end (collision or full coverage) the coverage stays where it is.
  recorder.Record(budget_s, env->coverage());
  result.collisions = env->collisions();
  result.uncertain_resolved = env->uncertain_resolved();
  result.final_coverage = env->coverage();
  result.steps = env->steps();
  result.policy_ms_per_step = result.steps > 0 ? policy_ms / result.steps : 0.0;
  return result;
}

}  // namespace rackscan::navigation
