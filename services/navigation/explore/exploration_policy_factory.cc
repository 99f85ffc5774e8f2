// The factory of services/navigation/exploration_policy.h.

#include <optional>
#include <string>

#include <spdlog/spdlog.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/frontier_policy.h"
#include "services/navigation/explore/rl_policy.h"

namespace rackscan::navigation {

absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateExplorationPolicy(const ExplorationPolicyOptions& options) {
  FrontierPolicyOptions frontier;
  frontier.ego = options.ego;
  if (options.backend == "frontier") return CreateFrontierPolicy(frontier);
  if (options.backend == "random") return CreateRandomPolicy(options.seed);
  if (options.backend != "rl") {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown exploration backend '", options.backend, "': use \"rl\", \"frontier\" or \"random\""));
  }
  const std::string path = options.policy_path.empty() ? DefaultPolicyPath() : options.policy_path;
  std::optional<ActionShieldOptions> shield;
  if (options.shield_rl_actions) shield = ActionShieldOptions{};
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> rl = CreateRlPolicy(path, options.seed, options.ego, shield);
  // Only the shipped policy may be missing (a build without the trained file); a policy the options name must
  // be there, or the vehicles would explore with another one than the operator chose.
  if (absl::IsNotFound(rl.status()) && options.policy_path.empty()) {
    spdlog::warn("exploration: {}; falling back to the frontier policy", std::string(rl.status().message()));
    return CreateFrontierPolicy(frontier);
  }
  return rl;
}

}  // namespace rackscan::navigation
