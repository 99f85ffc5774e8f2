// rackscan-train-policy: trains the rl exploration policy from scratch with PPO (ppo_trainer.h).
//
//   rackscan-train-policy --seed S --iterations N --out DIR [--num-envs 8] [--rollout-steps 128]
//                         [--threads 1] [--checkpoint-every 5] [--init WEIGHTS] [--wide-warehouses 0|1]
//
// Writes into DIR, as it goes: curve.csv (one row per iteration: iteration, env_steps, mean_episode_reward,
// coverage, collision_rate, episodes, entropy, wall_s), a checkpoint (policy.pt, optimizer.pt,
// trainer_state.txt) every --checkpoint-every iterations and at the end, and best_policy.pt (+ best.txt) each
// time the windowed score (mean final coverage minus collision rate) improves. Run it again with the same DIR
// and seed to resume from the last checkpoint; --iterations is the total count, not the count to add.
// --init starts a new run (no checkpoint in DIR yet) from a policy file instead of random weights: a second
// training stage, with a fresh optimiser and counters; use another --seed to train on unseen warehouses.
// --wide-warehouses 1 draws cross aisles up to 8 m, side lanes up to 4 m and up to 8 clutter boxes (the 3D
// simulator's geometry); a resumed run must be given the same value.

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "absl/strings/numbers.h"
#include "services/navigation/explore/ppo_trainer.h"

namespace {

constexpr int kMinEpisodesForBest = 10;

int Usage(const std::string& message) {
  std::cerr << "error: " << message << "\nusage: rackscan-train-policy --seed S --iterations N --out DIR "
            << "[--num-envs 8] [--rollout-steps 128] [--threads 1] [--checkpoint-every 5] [--init WEIGHTS] "
            << "[--wide-warehouses 0|1]\n";
  return 2;
}

}  // namespace

namespace {

// The 3D simulator's warehouses (services/simulator/world.h) have 7 m cross aisles, clutter along the end walls
// and columns in a band along a side wall: wider than the generator's defaults, which the 2D evaluation keeps.
void WidenWarehouses(rackscan::navigation::WarehouseGenOptions* warehouse) {
  warehouse->max_cross_aisle_m = 8.0;
  warehouse->max_side_lane_m = 4.0;
  warehouse->max_obstacles = 8;
}

}  // namespace

int main(int argc, char** argv) {
  rackscan::navigation::PpoOptions options;
  int iterations = 0;
  int checkpoint_every = 5;
  std::string out_dir;
  std::string init_path;
  bool have_seed = false;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return Usage("flag " + flag + " needs a value");
    const std::string value = argv[++i];
    int64_t number = 0;
    const bool numeric = absl::SimpleAtoi(value, &number);
    if (flag == "--out") {
      out_dir = value;
    } else if (flag == "--init") {
      init_path = value;
    } else if (!numeric || number < 0) {
      return Usage("flag " + flag + " needs a non-negative integer, got '" + value + "'");
    } else if (flag == "--seed") {
      options.seed = static_cast<uint64_t>(number);
      have_seed = true;
    } else if (flag == "--iterations") {
      iterations = static_cast<int>(number);
    } else if (flag == "--num-envs") {
      options.num_envs = static_cast<int>(number);
    } else if (flag == "--rollout-steps") {
      options.rollout_steps = static_cast<int>(number);
    } else if (flag == "--threads") {
      options.torch_threads = static_cast<int>(number);
    } else if (flag == "--checkpoint-every") {
      checkpoint_every = static_cast<int>(number);
    } else if (flag == "--wide-warehouses") {
      if (number > 1) return Usage("--wide-warehouses takes 0 or 1, got " + value);
      if (number == 1) WidenWarehouses(&options.env.warehouse);
    } else {
      return Usage("unknown flag " + flag);
    }
  }
  if (!have_seed || iterations < 1 || out_dir.empty() || checkpoint_every < 1) {
    return Usage("--seed, --iterations >= 1 and --out are required");
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Usage("cannot create " + out_dir + ": " + ec.message());

  auto trainer = rackscan::navigation::PpoTrainer::Create(options);
  if (!trainer.ok()) {
    std::cerr << "error: " << trainer.status() << "\n";
    return 1;
  }
  absl::Status loaded = (*trainer)->LoadCheckpoint(out_dir);
  if (loaded.ok()) {
    std::cerr << "resuming from " << out_dir << " at iteration " << (*trainer)->last_stats().iteration << "\n";
  } else if (!absl::IsNotFound(loaded)) {
    std::cerr << "error: " << loaded << "\n";
    return 1;
  } else if (!init_path.empty()) {
    if (absl::Status s = (*trainer)->LoadPolicy(init_path); !s.ok()) {
      std::cerr << "error: " << s << "\n";
      return 1;
    }
    std::cerr << "starting from the weights in " << init_path << "\n";
  }
  double best_score = -1e9;
  {
    std::ifstream best(out_dir + "/best.txt");
    std::string key;
    int best_iteration = 0;
    if (best >> key >> best_iteration >> key >> best_score) {
      std::cerr << "best so far: iteration " << best_iteration << " score " << best_score << "\n";
    }
  }
  const std::string curve_path = out_dir + "/curve.csv";
  const bool new_curve = !std::filesystem::exists(curve_path) || !loaded.ok();
  std::ofstream curve(curve_path, new_curve ? std::ios::trunc : std::ios::app);
  if (new_curve) curve << "iteration,env_steps,mean_episode_reward,coverage,collision_rate,episodes,entropy,wall_s\n";
  const auto start = std::chrono::steady_clock::now();
  while ((*trainer)->last_stats().iteration < iterations) {
    auto stats = (*trainer)->RunIteration();
    if (!stats.ok()) {
      std::cerr << "error: " << stats.status() << "\n";
      return 1;
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    curve << stats->iteration << "," << stats->env_steps << "," << stats->mean_episode_reward << ","
          << stats->mean_coverage << "," << stats->collision_rate << "," << stats->episodes << "," << stats->entropy
          << "," << wall_s << std::endl;
    std::cerr << "iter " << stats->iteration << " steps " << stats->env_steps << " reward "
              << stats->mean_episode_reward << " coverage " << stats->mean_coverage << " collisions "
              << stats->collision_rate << " entropy " << stats->entropy << " vloss " << stats->value_loss << " wall "
              << wall_s << "s\n";
    const double score = stats->mean_coverage - stats->collision_rate;
    if (stats->episodes >= kMinEpisodesForBest && score > best_score) {
      best_score = score;
      if (absl::Status s = (*trainer)->SavePolicy(out_dir + "/best_policy.pt"); !s.ok()) {
        std::cerr << "error: " << s << "\n";
        return 1;
      }
      std::ofstream best(out_dir + "/best.txt", std::ios::trunc);
      best << "iteration " << stats->iteration << " score " << best_score << "\n";
    }
    if (stats->iteration % checkpoint_every == 0 || stats->iteration == iterations) {
      if (absl::Status s = (*trainer)->SaveCheckpoint(out_dir); !s.ok()) {
        std::cerr << "error: " << s << "\n";
        return 1;
      }
    }
  }
  return 0;
}
