#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_PPO_TRAINER_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_PPO_TRAINER_H_

// Proximal Policy Optimization (Schulman et al. 2017) of the exploration policy (policy_network.h) in the 2D
// training environment (training_env.h): vectorised environments stepped in lockstep, generalized advantage
// estimation, the clipped surrogate objective, a value loss and an entropy bonus, Adam with gradient clipping.
//
// Seeding: torch::manual_seed(seed) for the weights and the action sampling; the training warehouses have the
// seeds kFirstTrainingWarehouseSeed + seed * kTrainingSeedStride + k for k = 0, 1, 2, ... (one per episode),
// so training never sees the evaluation warehouses (seeds below kFirstTrainingWarehouseSeed).
// Threading: single-threaded apart from libtorch's intra-op threads (options.torch_threads).

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "services/navigation/explore/policy_network.h"
#include "services/navigation/explore/training_env.h"

namespace rackscan::navigation {

inline constexpr uint64_t kTrainingSeedStride = 10000000;

struct PpoOptions {
  uint64_t seed = 1;
  int num_envs = 8;          // environments stepped in lockstep
  int rollout_steps = 128;   // steps per environment per iteration
  int epochs = 3;            // passes over each rollout
  int minibatch_size = 512;  // samples per gradient step
  double learning_rate = 3e-4;
  double gamma = 0.99;       // discount per control step
  double gae_lambda = 0.95;
  double clip_epsilon = 0.2;
  double entropy_coef = 0.01;
  double value_coef = 0.5;
  double max_grad_norm = 0.5;
  int torch_threads = 1;
  int stats_window_episodes = 20;  // the curve averages the last this many finished episodes
  TrainingEnvOptions env;
};

struct IterationStats {
  int iteration = 0;        // 1-based count of finished iterations
  int64_t env_steps = 0;    // total environment steps so far
  double mean_episode_reward = 0.0;  // over the last stats_window_episodes finished episodes (NaN before any)
  double mean_coverage = 0.0;        // final coverage of those episodes, [0, 1]
  double collision_rate = 0.0;       // fraction of those episodes that ended in a collision
  int episodes = 0;                  // total finished episodes
  double entropy = 0.0;              // mean policy entropy of the last epoch, nats
  double policy_loss = 0.0;
  double value_loss = 0.0;
};

class PpoTrainer {
 public:
  // INVALID_ARGUMENT for bad options (non-positive counts or rates, bad environment options).
  static absl::StatusOr<std::unique_ptr<PpoTrainer>> Create(const PpoOptions& options);

  // Collects one rollout and optimises on it.
  absl::StatusOr<IterationStats> RunIteration();

  // Writes the network (policy.pt), the optimiser (optimizer.pt) and the counters (trainer_state.txt) into
  // `dir`, which must exist. Environments restart their episodes after a resume.
  absl::Status SaveCheckpoint(const std::string& dir) const;
  // Loads what SaveCheckpoint wrote. NOT_FOUND when there is no checkpoint, INVALID_ARGUMENT when it is
  // malformed or from a different network.
  absl::Status LoadCheckpoint(const std::string& dir);
  // Writes only the network weights (the file the rl backend loads).
  absl::Status SavePolicy(const std::string& path) const;
  // Starts from the weights SavePolicy wrote (a fine-tune: the optimiser and the counters stay fresh).
  // NOT_FOUND when `path` does not exist, INVALID_ARGUMENT when it holds another network.
  absl::Status LoadPolicy(const std::string& path);

  const IterationStats& last_stats() const { return stats_; }
  PolicyNet& network() { return network_; }

 private:
  explicit PpoTrainer(const PpoOptions& options);
  absl::Status ResetEnv(size_t index);

  PpoOptions options_;
  PolicyNet network_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::vector<TrainingEnv> envs_;
  uint64_t next_episode_ = 0;
  IterationStats stats_;
  std::vector<double> recent_rewards_;
  std::vector<double> recent_coverage_;
  std::vector<int> recent_collisions_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_PPO_TRAINER_H_
