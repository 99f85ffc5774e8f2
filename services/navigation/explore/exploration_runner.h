#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_EXPLORATION_RUNNER_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_EXPLORATION_RUNNER_H_

// One exploration run of a policy in the 2D environment (training_env.h), as the explore evaluation scores
// it: the policy drives from the environment's start pose for a fixed time; the run stops early at a collision
// (the environment ends the episode) or when every rack face has been seen.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/training_env.h"

namespace rackscan::navigation {

struct ExplorationRunOptions {
  TrainingEnvOptions env;        // max_episode_steps is replaced by minutes / control step
  double minutes = 10.0;         // simulated time budget
  double sample_period_s = 10.0; // one coverage sample per this many simulated seconds
};

struct ExplorationRunResult {
  uint64_t warehouse_seed = 0;
  // Fraction of rack face segments seen at t = 0, period, 2 * period, ... up to the budget (inclusive).
  std::vector<double> coverage_curve;
  std::optional<double> time_to_90_s;  // first step time with coverage >= 0.9; empty when never reached
  std::optional<double> time_to_95_s;
  int collisions = 0;
  int uncertain_resolved = 0;
  int uncertain_total = 0;
  int face_segments = 0;
  double final_coverage = 0.0;
  int steps = 0;
  double policy_ms_per_step = 0.0;  // wall time of ChooseAction, mean
  // Per step: the pose before the step and the action chosen (for looking at where a policy stalls).
  std::vector<Pose2> poses;
  std::vector<int> actions;
  // The 3D runs' contacts, as counted in `collisions` (the first refused move of each run of them; empty in
  // 2D): when, what was hit (the simulator's CollisionTargetName: "static", "box", "vehicle", "agv",
  // "out_of_bounds"), its id (-1: static structure) and its speed then (0: it stood still, so the AGV drove
  // into it).
  struct Contact {
    double stamp_s = 0.0;
    std::string target;
    int32_t object_id = -1;
    double target_speed_mps = 0.0;
  };
  std::vector<Contact> contacts;
};

// Fills a result's coverage_curve (one sample per period, from t = 0 to the budget) and its times to 90 % and
// 95 % from coverage readings given in time order. Shared by the 2D and the 3D runs (sim_exploration.h).
class CoverageRecorder {
 public:
  CoverageRecorder(double budget_s, double sample_period_s, ExplorationRunResult* result)
      : budget_s_(budget_s), sample_period_s_(sample_period_s), result_(result) {}
  void Record(double time_s, double coverage);

 private:
  double budget_s_;
  double sample_period_s_;
  ExplorationRunResult* result_;
  double next_sample_s_ = 0.0;
};

// Resets the policy, runs it in the warehouse of `warehouse_seed`. INVALID_ARGUMENT for a non-positive budget
// or period; the policy's error when it fails.
absl::StatusOr<ExplorationRunResult> RunExploration(ExplorationPolicy& policy, uint64_t warehouse_seed,
                                                    const ExplorationRunOptions& options);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_EXPLORATION_RUNNER_H_
