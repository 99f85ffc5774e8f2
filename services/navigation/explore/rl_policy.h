#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_RL_POLICY_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_RL_POLICY_H_

// The "rl" backend of exploration_policy.h: the PPO-trained network (policy_network.h) loaded from a weights
// file written by rackscan-train-policy. Each call runs the network on the ego image and the speed and samples
// an action from the policy's distribution with a generator seeded by `seed` (a stochastic policy, as trained;
// the same seed and inputs give the same actions). Inference runs on the CPU with libtorch's current thread
// setting. With a shield (action_shield.h), actions the shield does not allow get probability zero and the
// rest are renormalised before sampling; the shield checks ExplorationInput::obstacle_bounds when given, else
// the ego image.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/action_shield.h"

namespace rackscan::navigation {

// The weights shipped in services/navigation/explore/policy/.
std::string DefaultPolicyPath();

// NOT_FOUND when `path` does not exist; INVALID_ARGUMENT when it is not a weights file of this network, the
// ego options are not the 64 px images it was trained on, or the shield options are bad.
absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateRlPolicy(const std::string& path, uint64_t seed,
                                                                  const EgoImageOptions& ego,
                                                                  std::optional<ActionShieldOptions> shield);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_RL_POLICY_H_
