// rackscan-eval explore: the exploration policies in the 2D environment (training_env.h) on warehouses that
// training never used (PPO trains on warehouse seeds >= kFirstTrainingWarehouseSeed = 1000; --seed must be
// below that), or with --world 3d in the 3D simulator through the navigation controller (sim_exploration.h).
//
//   rackscan-eval explore --seed S --policy rl|frontier|random --minutes M [--seeds K] [--policy-path FILE]
//                         [--sample-period-s 10] [--trace-dir DIR] [--no-shield] [--json]
//                         [--world 2d|3d] [--warehouse small|medium|large] [--obstacles remembered|latest_scan]
//                         [--vehicles none|detector|truth]
// --no-shield runs the rl network without its action shield (action_shield.h), to measure the bare policy.
// --trace-dir writes DIR/trace_SEED.csv: the pose before each step and the action chosen (-1: stopped).
// --warehouse, --obstacles and --vehicles are for --world 3d only (the simulator's preset; what the controller
// takes as obstacles, as the navigation option `obstacles`; whether the safety check also gets tracked vehicles:
// from the vehicle detection library on the AGV's scans, or the traffic's true poses and velocities). In 3D, collisions are the simulator's contacts
// and uncertain_* are 0 (no inventory mapping in the loop).
//
// Runs warehouses S, S+1, ..., S+K-1 (K = 1 by default). JSON (last stdout line): seed, policy, minutes,
// coverage_curve (fraction of rack faces seen, one sample per period; with K > 1 the mean over the
// warehouses), time_to_90_s and time_to_95_s (with K > 1 the mean over runs that reached it, null when none
// did), collisions (total), uncertain_resolved (total), and per_seed[] with each run's figures; in 3D each
// run's contacts[] say when (t_s), what was hit (target), its id (object_id) and its speed (target_speed_mps;
// 0: it stood still).

#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/exploration_runner.h"
#include "services/navigation/sim_exploration.h"
#include "services/simulator/world.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::navigation {
namespace {

nlohmann::json OptionalSeconds(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

nlohmann::json MeanOfReached(const std::vector<std::optional<double>>& values) {
  double sum = 0.0;
  int count = 0;
  for (const auto& v : values) {
    if (v) {
      sum += *v;
      ++count;
    }
  }
  return count > 0 ? nlohmann::json(sum / count) : nlohmann::json(nullptr);
}

int RunExploreEval(const eval::EvalArgs& args) {
  auto seed = args.GetSeed("seed", 1);
  auto seeds = args.GetInt("seeds", 1);
  auto minutes = args.GetDouble("minutes", 10.0);
  auto period = args.GetDouble("sample-period-s", 10.0);
  const std::string backend = args.GetString("policy", "rl");
  const std::string policy_path = args.GetString("policy-path", "");
  const std::string trace_dir = args.GetString("trace-dir", "");
  const bool json = args.GetBool("json");
  const bool shield = !args.GetBool("no-shield");
  const std::string world = args.GetString("world", "2d");
  const std::string warehouse_name = args.GetString("warehouse", "small");
  const std::string obstacles = args.GetString("obstacles", "remembered");
  const std::string vehicles = args.GetString("vehicles", "none");
  for (const absl::Status& s : {seed.status(), seeds.status(), minutes.status(), period.status(), args.Finish()}) {
    if (!s.ok()) {
      std::cerr << "explore: " << s << "\n";
      return 2;
    }
  }
  if (*seeds < 1 || *seed + *seeds > static_cast<int64_t>(kFirstTrainingWarehouseSeed)) {
    std::cerr << "explore: evaluation warehouses must be in [0, " << kFirstTrainingWarehouseSeed
              << ") (training uses the seeds above), got --seed " << *seed << " --seeds " << *seeds << "\n";
    return 2;
  }
  if (world != "2d" && world != "3d") {
    std::cerr << "explore: --world must be 2d or 3d, got '" << world << "'\n";
    return 2;
  }
  const absl::StatusOr<sim::WarehousePreset> warehouse = sim::ParseWarehousePreset(warehouse_name);
  if (!warehouse.ok()) {
    std::cerr << "explore: --warehouse: " << warehouse.status().message() << "\n";
    return 2;
  }
  if (obstacles != "remembered" && obstacles != "latest_scan") {
    std::cerr << "explore: --obstacles must be remembered or latest_scan, got '" << obstacles << "'\n";
    return 2;
  }
  if (vehicles != "none" && vehicles != "detector" && vehicles != "truth") {
    std::cerr << "explore: --vehicles must be none, detector or truth, got '" << vehicles << "'\n";
    return 2;
  }
  ExplorationPolicyOptions policy_options;
  policy_options.backend = backend;
  policy_options.policy_path = policy_path;
  policy_options.seed = static_cast<uint64_t>(*seed);
  policy_options.shield_rl_actions = shield;
  auto policy = CreateExplorationPolicy(policy_options);
  if (!policy.ok()) {
    std::cerr << "explore: " << policy.status() << "\n";
    return 1;
  }
  std::cerr << "explore: policy '" << backend << "' runs as backend '" << (*policy)->Name() << "'\n";
  ExplorationRunOptions run_options;
  run_options.minutes = *minutes;
  run_options.sample_period_s = *period;
  SimExplorationOptions sim_options;
  sim_options.warehouse = *warehouse;
  sim_options.minutes = *minutes;
  sim_options.sample_period_s = *period;
  sim_options.navigator.remember_obstacles = obstacles == "remembered";
  sim_options.navigator.dynamic_vehicles = vehicles == "truth"      ? DynamicVehicleSource::kTruth
                                           : vehicles == "detector" ? DynamicVehicleSource::kDetector
                                                                    : DynamicVehicleSource::kNone;
  nlohmann::json per_seed = nlohmann::json::array();
  std::vector<double> mean_curve;
  std::vector<std::optional<double>> t90;
  std::vector<std::optional<double>> t95;
  int collisions = 0;
  int resolved = 0;
  int uncertain_total = 0;
  double ms_per_step = 0.0;
  for (int64_t k = 0; k < *seeds; ++k) {
    const uint64_t warehouse_seed = static_cast<uint64_t>(*seed + k);
    auto result = world == "3d" ? RunSimExploration(policy_options, warehouse_seed, sim_options)
                                : RunExploration(**policy, warehouse_seed, run_options);
    if (!result.ok()) {
      std::cerr << "explore: warehouse " << warehouse_seed << ": " << result.status() << "\n";
      return 1;
    }
    std::cerr << "explore: warehouse " << warehouse_seed << " faces " << result->face_segments << " coverage "
              << result->final_coverage << " t90 " << (result->time_to_90_s ? *result->time_to_90_s : -1.0)
              << " collisions " << result->collisions << " resolved " << result->uncertain_resolved << "/"
              << result->uncertain_total << " policy ms/step " << result->policy_ms_per_step << "\n";
    if (mean_curve.empty()) mean_curve.assign(result->coverage_curve.size(), 0.0);
    for (size_t i = 0; i < mean_curve.size() && i < result->coverage_curve.size(); ++i) {
      mean_curve[i] += result->coverage_curve[i] / static_cast<double>(*seeds);
    }
    if (!trace_dir.empty()) {
      const std::string path = absl::StrCat(trace_dir, "/trace_", warehouse_seed, ".csv");
      std::ofstream trace(path, std::ios::trunc);
      trace << "step,x_m,y_m,yaw_rad,action\n";
      for (size_t i = 0; i < result->poses.size(); ++i) {
        trace << i << "," << result->poses[i].x_m << "," << result->poses[i].y_m << "," << result->poses[i].yaw_rad << ","
              << result->actions[i] << "\n";
      }
      if (!trace) {
        std::cerr << "explore: cannot write " << path << "\n";
        return 1;
      }
    }
    t90.push_back(result->time_to_90_s);
    t95.push_back(result->time_to_95_s);
    collisions += result->collisions;
    resolved += result->uncertain_resolved;
    uncertain_total += result->uncertain_total;
    ms_per_step += result->policy_ms_per_step / static_cast<double>(*seeds);
    nlohmann::json contacts = nlohmann::json::array();
    for (const ExplorationRunResult::Contact& contact : result->contacts) {
      contacts.push_back({{"t_s", contact.stamp_s},
                          {"target", contact.target},
                          {"object_id", contact.object_id},
                          {"target_speed_mps", contact.target_speed_mps}});
    }
    per_seed.push_back({{"seed", warehouse_seed},
                        {"coverage_curve", result->coverage_curve},
                        {"final_coverage", result->final_coverage},
                        {"time_to_90_s", OptionalSeconds(result->time_to_90_s)},
                        {"time_to_95_s", OptionalSeconds(result->time_to_95_s)},
                        {"collisions", result->collisions},
                        {"contacts", contacts},
                        {"uncertain_resolved", result->uncertain_resolved},
                        {"uncertain_total", result->uncertain_total},
                        {"face_segments", result->face_segments}});
  }
  int reached_90 = 0;
  int reached_95 = 0;
  for (const auto& v : t90) reached_90 += v ? 1 : 0;
  for (const auto& v : t95) reached_95 += v ? 1 : 0;
  nlohmann::json out = {{"seed", *seed},
                        {"world", world},
                        {"seeds", *seeds},
                        {"policy", backend},
                        {"backend", (*policy)->Name()},
                        {"shield", (*policy)->Name() == "rl" && shield},
                        {"minutes", *minutes},
                        {"sample_period_s", *period},
                        {"coverage_curve", mean_curve},
                        {"time_to_90_s", *seeds == 1 ? OptionalSeconds(t90[0]) : MeanOfReached(t90)},
                        {"time_to_95_s", *seeds == 1 ? OptionalSeconds(t95[0]) : MeanOfReached(t95)},
                        {"runs_reaching_90", reached_90},
                        {"runs_reaching_95", reached_95},
                        {"collisions", collisions},
                        {"uncertain_resolved", resolved},
                        {"uncertain_total", uncertain_total},
                        {"policy_ms_per_step", ms_per_step},
                        {"per_seed", per_seed}};
  if (world == "3d") {
    out["warehouse"] = warehouse_name;
    out["obstacles"] = obstacles;
    out["vehicles"] = vehicles;
  }
  if (json) {
    std::cout << out.dump() << std::endl;
  } else {
    std::cout << out.dump(2) << std::endl;
  }
  return 0;
}

}  // namespace
}  // namespace rackscan::navigation

RACKSCAN_EVAL_SUBCOMMAND("explore",
                         "exploration policies (rl, frontier, random) in the 2D warehouse environment or the 3D simulator",
                         rackscan::navigation::RunExploreEval);
