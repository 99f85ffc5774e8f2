#include "services/navigation/explore/ppo_trainer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "common/kinematics/bicycle_model.h"

namespace rackscan::navigation {
namespace {

constexpr char kPolicyFile[] = "policy.pt";
constexpr char kOptimizerFile[] = "optimizer.pt";
constexpr char kStateFile[] = "trainer_state.txt";
// Advantages are normalised with this guard against a zero standard deviation.
constexpr double kAdvantageEpsilon = 1e-8;

double MeanOf(const std::vector<double>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

}  // namespace

PpoTrainer::PpoTrainer(const PpoOptions& options) : options_(options) {}

absl::StatusOr<std::unique_ptr<PpoTrainer>> PpoTrainer::Create(const PpoOptions& options) {
  if (options.num_envs < 1 || options.rollout_steps < 1 || options.epochs < 1 || options.minibatch_size < 1 ||
      options.torch_threads < 1 || options.stats_window_episodes < 1) {
    return absl::InvalidArgumentError("PPO counts (envs, rollout steps, epochs, minibatch, threads, window) must be >= 1");
  }
  if (!(options.learning_rate > 0.0) || !(options.gamma > 0.0 && options.gamma <= 1.0) ||
      !(options.gae_lambda >= 0.0 && options.gae_lambda <= 1.0) || !(options.clip_epsilon > 0.0) ||
      !(options.entropy_coef >= 0.0) || !(options.value_coef >= 0.0) || !(options.max_grad_norm > 0.0)) {
    return absl::InvalidArgumentError("PPO rates: need lr > 0, 0 < gamma <= 1, 0 <= lambda <= 1, clip > 0, "
                                      "entropy and value coefficients >= 0, max grad norm > 0");
  }
  if (options.env.ego.size_px != kPolicyImageSizePx) {
    return absl::InvalidArgumentError(absl::StrCat("the policy network takes ", kPolicyImageSizePx,
                                                   " px ego images, the environment makes ", options.env.ego.size_px));
  }
  std::unique_ptr<PpoTrainer> trainer(new PpoTrainer(options));
  torch::manual_seed(options.seed);
  torch::set_num_threads(options.torch_threads);
  trainer->network_ = PolicyNet();
  trainer->optimizer_ = std::make_unique<torch::optim::Adam>(
      trainer->network_->parameters(), torch::optim::AdamOptions(options.learning_rate).eps(1e-5));
  for (int i = 0; i < options.num_envs; ++i) {
    absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(options.env);
    if (!env.ok()) return env.status();
    trainer->envs_.push_back(*std::move(env));
  }
  for (size_t i = 0; i < trainer->envs_.size(); ++i) {
    if (absl::Status s = trainer->ResetEnv(i); !s.ok()) return s;
  }
  return trainer;
}

absl::Status PpoTrainer::ResetEnv(size_t index) {
  const uint64_t warehouse_seed = kFirstTrainingWarehouseSeed + options_.seed * kTrainingSeedStride + next_episode_++;
  return envs_[index].Reset(warehouse_seed);
}

absl::StatusOr<IterationStats> PpoTrainer::RunIteration() {
  const int64_t n = options_.num_envs;
  const int64_t t_max = options_.rollout_steps;
  const int64_t pixels = static_cast<int64_t>(kPolicyImageChannels) * kPolicyImageSizePx * kPolicyImageSizePx;
  torch::Tensor obs = torch::zeros({t_max, n, kPolicyImageChannels, kPolicyImageSizePx, kPolicyImageSizePx});
  torch::Tensor speeds = torch::zeros({t_max, n, 1});
  torch::Tensor actions = torch::zeros({t_max, n}, torch::kLong);
  torch::Tensor log_probs = torch::zeros({t_max, n});
  torch::Tensor values = torch::zeros({t_max + 1, n});
  torch::Tensor rewards = torch::zeros({t_max, n});
  torch::Tensor dones = torch::zeros({t_max, n});

  network_->eval();
  for (int64_t t = 0; t < t_max; ++t) {
    float* obs_ptr = obs[t].data_ptr<float>();
    for (int64_t i = 0; i < n; ++i) {
      envs_[static_cast<size_t>(i)].ObserveInto(obs_ptr + i * pixels);
      speeds[t][i][0] = envs_[static_cast<size_t>(i)].speed_mps() / kPolicySpeedScaleMps;
    }
    torch::NoGradGuard no_grad;
    PolicyOutput out = network_->forward(obs[t], speeds[t]);
    torch::Tensor log_softmax = torch::log_softmax(out.logits, 1);
    torch::Tensor chosen = torch::multinomial(log_softmax.exp(), 1).squeeze(1);
    actions[t] = chosen;
    log_probs[t] = log_softmax.gather(1, chosen.unsqueeze(1)).squeeze(1);
    values[t] = out.value;
    auto chosen_a = chosen.accessor<int64_t, 1>();
    for (int64_t i = 0; i < n; ++i) {
      TrainingEnv& env = envs_[static_cast<size_t>(i)];
      absl::StatusOr<StepResult> step = env.Step(static_cast<int>(chosen_a[i]));
      if (!step.ok()) return step.status();
      rewards[t][i] = step->reward;
      if (step->done) {
        dones[t][i] = 1.0f;
        recent_rewards_.push_back(env.episode_reward());
        recent_coverage_.push_back(env.coverage());
        recent_collisions_.push_back(env.collisions() > 0 ? 1 : 0);
        ++stats_.episodes;
        if (absl::Status s = ResetEnv(static_cast<size_t>(i)); !s.ok()) return s;
      }
    }
  }
  {
    torch::NoGradGuard no_grad;
    torch::Tensor last_obs = torch::zeros({n, kPolicyImageChannels, kPolicyImageSizePx, kPolicyImageSizePx});
    torch::Tensor last_speed = torch::zeros({n, 1});
    for (int64_t i = 0; i < n; ++i) {
      envs_[static_cast<size_t>(i)].ObserveInto(last_obs.data_ptr<float>() + i * pixels);
      last_speed[i][0] = envs_[static_cast<size_t>(i)].speed_mps() / kPolicySpeedScaleMps;
    }
    values[t_max] = network_->forward(last_obs, last_speed).value;
  }
  // Generalized advantage estimation; a finished episode does not bootstrap from the next one.
  torch::Tensor advantages = torch::zeros({t_max, n});
  torch::Tensor gae = torch::zeros({n});
  for (int64_t t = t_max - 1; t >= 0; --t) {
    torch::Tensor not_done = 1.0 - dones[t];
    torch::Tensor delta = rewards[t] + options_.gamma * values[t + 1] * not_done - values[t];
    gae = delta + options_.gamma * options_.gae_lambda * not_done * gae;
    advantages[t] = gae;
  }
  torch::Tensor returns = advantages + values.slice(0, 0, t_max);

  const int64_t batch = t_max * n;
  torch::Tensor b_obs = obs.reshape({batch, kPolicyImageChannels, kPolicyImageSizePx, kPolicyImageSizePx});
  torch::Tensor b_speed = speeds.reshape({batch, 1});
  torch::Tensor b_actions = actions.reshape({batch});
  torch::Tensor b_log_probs = log_probs.reshape({batch});
  torch::Tensor b_adv = advantages.reshape({batch});
  b_adv = (b_adv - b_adv.mean()) / (b_adv.std() + kAdvantageEpsilon);
  torch::Tensor b_returns = returns.reshape({batch});

  network_->train();
  double entropy_sum = 0.0;
  double policy_loss_sum = 0.0;
  double value_loss_sum = 0.0;
  int minibatches = 0;
  for (int epoch = 0; epoch < options_.epochs; ++epoch) {
    torch::Tensor permutation = torch::randperm(batch, torch::kLong);
    const bool last_epoch = epoch + 1 == options_.epochs;
    for (int64_t start = 0; start < batch; start += options_.minibatch_size) {
      torch::Tensor idx = permutation.slice(0, start, std::min<int64_t>(start + options_.minibatch_size, batch));
      PolicyOutput out = network_->forward(b_obs.index_select(0, idx), b_speed.index_select(0, idx));
      torch::Tensor log_softmax = torch::log_softmax(out.logits, 1);
      torch::Tensor new_log_prob = log_softmax.gather(1, b_actions.index_select(0, idx).unsqueeze(1)).squeeze(1);
      torch::Tensor entropy = -(log_softmax.exp() * log_softmax).sum(1).mean();
      torch::Tensor ratio = (new_log_prob - b_log_probs.index_select(0, idx)).exp();
      torch::Tensor adv = b_adv.index_select(0, idx);
      torch::Tensor policy_loss =
          -torch::min(ratio * adv, torch::clamp(ratio, 1.0 - options_.clip_epsilon, 1.0 + options_.clip_epsilon) * adv)
               .mean();
      torch::Tensor value_loss = (out.value - b_returns.index_select(0, idx)).pow(2).mean();
      torch::Tensor loss = policy_loss + options_.value_coef * value_loss - options_.entropy_coef * entropy;
      optimizer_->zero_grad();
      loss.backward();
      torch::nn::utils::clip_grad_norm_(network_->parameters(), options_.max_grad_norm);
      optimizer_->step();
      if (last_epoch) {
        entropy_sum += entropy.item<double>();
        policy_loss_sum += policy_loss.item<double>();
        value_loss_sum += value_loss.item<double>();
        ++minibatches;
      }
    }
  }
  const size_t window = static_cast<size_t>(options_.stats_window_episodes);
  auto trim = [window](auto& v) {
    if (v.size() > window) v.erase(v.begin(), v.end() - static_cast<std::ptrdiff_t>(window));
  };
  trim(recent_rewards_);
  trim(recent_coverage_);
  trim(recent_collisions_);
  ++stats_.iteration;
  stats_.env_steps += batch;
  stats_.mean_episode_reward = MeanOf(recent_rewards_);
  stats_.mean_coverage = MeanOf(recent_coverage_);
  std::vector<double> collisions(recent_collisions_.begin(), recent_collisions_.end());
  stats_.collision_rate = MeanOf(collisions);
  stats_.entropy = entropy_sum / std::max(1, minibatches);
  stats_.policy_loss = policy_loss_sum / std::max(1, minibatches);
  stats_.value_loss = value_loss_sum / std::max(1, minibatches);
  return stats_;
}

absl::Status PpoTrainer::SavePolicy(const std::string& path) const {
  try {
    torch::save(network_, path);
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("cannot write policy weights to ", path, ": ", e.what_without_backtrace()));
  }
  return absl::OkStatus();
}

absl::Status PpoTrainer::LoadPolicy(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("no policy file at '", path, "'"));
  }
  try {
    torch::load(network_, path);
  } catch (const c10::Error& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path, "' is not a weights file of the exploration network: ", e.what_without_backtrace()));
  }
  return absl::OkStatus();
}

absl::Status PpoTrainer::SaveCheckpoint(const std::string& dir) const {
  if (absl::Status s = SavePolicy(dir + "/" + kPolicyFile); !s.ok()) return s;
  try {
    torch::save(*optimizer_, dir + "/" + kOptimizerFile);
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("cannot write the optimiser state to ", dir, ": ", e.what_without_backtrace()));
  }
  std::ofstream state(dir + "/" + kStateFile);
  state << "iteration " << stats_.iteration << "\nenv_steps " << stats_.env_steps << "\nepisodes " << stats_.episodes
        << "\nnext_episode " << next_episode_ << "\nseed " << options_.seed << "\n";
  if (!state) return absl::InternalError(absl::StrCat("cannot write ", dir, "/", kStateFile));
  return absl::OkStatus();
}

absl::Status PpoTrainer::LoadCheckpoint(const std::string& dir) {
  std::ifstream state(dir + "/" + kStateFile);
  if (!state) return absl::NotFoundError(absl::StrCat("no checkpoint in ", dir));
  std::string key;
  int64_t value = 0;
  IterationStats stats;
  uint64_t next_episode = 0;
  uint64_t seed = 0;
  int fields = 0;
  while (state >> key >> value) {
    ++fields;
    if (key == "iteration") stats.iteration = static_cast<int>(value);
    else if (key == "env_steps") stats.env_steps = value;
    else if (key == "episodes") stats.episodes = static_cast<int>(value);
    else if (key == "next_episode") next_episode = static_cast<uint64_t>(value);
    else if (key == "seed") seed = static_cast<uint64_t>(value);
    else return absl::InvalidArgumentError(absl::StrCat(dir, "/", kStateFile, ": unknown key '", key, "'"));
  }
  if (fields != 5) return absl::InvalidArgumentError(absl::StrCat(dir, "/", kStateFile, " is malformed"));
  if (seed != options_.seed) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint in ", dir, " was trained with --seed ", seed, ", not ", options_.seed));
  }
  try {
    torch::load(network_, dir + "/" + kPolicyFile);
    torch::load(*optimizer_, dir + "/" + kOptimizerFile);
  } catch (const c10::Error& e) {
    return absl::InvalidArgumentError(absl::StrCat("cannot load the checkpoint in ", dir, ": ", e.what_without_backtrace()));
  }
  stats_ = stats;
  next_episode_ = next_episode;
  torch::manual_seed(options_.seed + static_cast<uint64_t>(stats.iteration));
  for (size_t i = 0; i < envs_.size(); ++i) {
    if (absl::Status s = ResetEnv(i); !s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace rackscan::navigation
