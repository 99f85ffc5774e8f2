#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORATION_POLICY_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORATION_POLICY_H_

// What drives a vehicle in EXPLORE mode: given the ego image (ego_image.h) and the vehicle's state, choose one of
// the 15 discrete actions (common/kinematics/bicycle_model.h). Backends, chosen by name in the options:
//   "rl"       the PPO policy trained by rackscan-train-policy (libtorch), loaded from a weights file;
//   "frontier" the classical baseline: closest frontier on an occupancy grid it accumulates from the ego
//              images, a planner on that grid and a path follower for the bicycle model;
//   "random"   uniform random actions (a floor for the evaluation), seeded.
// The factory falls back from "rl" to "frontier" when the policy file is missing, and says so in the log.
//
// Threading: one instance per vehicle; calls are serialized by the caller.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/ego_image.h"

namespace rackscan::navigation {

// How often the exploration policies choose an action, seconds: the 2D training environment holds each action
// this long, so the rl policy was trained, and the frontier baseline tuned, at this period. Callers that run a
// faster control loop (the navigation service at 10 Hz) hold the choice for this long between decisions.
inline constexpr double kPolicyDecisionPeriodS = 0.5;

struct ExplorationInput {
  const EgoImage* ego = nullptr;  // built at `pose`
  // An image at `pose` whose obstacle channel marks every obstacle near the vehicle in a pixel it overlaps, for
  // safety checks (the rl backend's action shield); null when `ego` already does. The navigation service's ego
  // image marks every pixel a lidar point falls in, so it is its own bound; the 2D training environment's
  // point-sampled image is not (training_env.h) and comes with one.
  const EgoImage* obstacle_bounds = nullptr;
  Pose2 pose;                     // world_from_vehicle
  double speed_mps = 0.0;         // current signed speed
  double stamp_s = 0.0;           // monotonic seconds, for policies that keep time
  // Per action, whether the vehicle's safety monitor would let it through now (not stop it); null when the
  // caller has no safety monitor (the 2D training environment). Policies choose among these actions when any is
  // allowed: the monitor, not the policy's own collision check, decides what moves.
  const std::array<bool, kinematics::kNumDiscreteActions>* safety_allowed = nullptr;
};

// True when `input` says nothing about the safety monitor or the monitor lets `action` through.
inline bool SafetyAllows(const ExplorationInput& input, int action) {
  return input.safety_allowed == nullptr || (*input.safety_allowed)[action];
}

class ExplorationPolicy {
 public:
  virtual ~ExplorationPolicy() = default;
  // An action index in [0, 15). INVALID_ARGUMENT for a malformed input (no or wrong-size ego image).
  virtual absl::StatusOr<int> ChooseAction(const ExplorationInput& input) = 0;
  // Forgets per-episode state (e.g. the frontier grid) before a new exploration run.
  virtual void Reset() = 0;
  virtual std::string Name() const = 0;
};

struct ExplorationPolicyOptions {
  std::string backend = "rl";  // "rl", "frontier" or "random"
  // The TorchScript / weights file of the rl backend; empty uses the shipped policy.
  std::string policy_path;
  uint64_t seed = 1;  // for "random" and any stochastic choice
  // The rl backend samples only among the actions the safety shield allows (explore/action_shield.h). Off
  // only to measure the bare policy.
  bool shield_rl_actions = true;
  EgoImageOptions ego;
};

absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateExplorationPolicy(const ExplorationPolicyOptions& options);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORATION_POLICY_H_
