#include "services/navigation/explore/rl_policy.h"

#include <array>
#include <cmath>
#include <filesystem>
#include <random>

#include <torch/torch.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/explore/frontier_policy.h"
#include "services/navigation/explore/policy_network.h"

namespace rackscan::navigation {
namespace {

// The ego image resolution the network was trained on (TrainingEnvOptions::ego).
constexpr double kTrainedMetresPerPixel = 0.25;
// Below this total probability of the allowed actions the policy's preference among them is noise.
constexpr double kMinAllowedProbability = 1e-6;

class RlPolicy : public ExplorationPolicy {
 public:
  RlPolicy(PolicyNet network, uint64_t seed, const EgoImageOptions& ego, std::optional<ActionShield> shield)
      : network_(std::move(network)), seed_(seed), rng_(seed), ego_(ego), shield_(std::move(shield)) {
    network_->eval();
  }

  absl::StatusOr<int> ChooseAction(const ExplorationInput& input) override {
    if (absl::Status s = ValidateExplorationInput(input, ego_); !s.ok()) return s;
    torch::NoGradGuard no_grad;
    // from_blob does not copy; the ego image outlives the call.
    torch::Tensor image = torch::from_blob(const_cast<float*>(input.ego->data().data()),
                                           {1, kPolicyImageChannels, kPolicyImageSizePx, kPolicyImageSizePx});
    torch::Tensor speed = torch::full({1, 1}, static_cast<float>(input.speed_mps / kPolicySpeedScaleMps));
    torch::Tensor probabilities = torch::softmax(network_->forward(image, speed).logits, 1).squeeze(0);
    auto p = probabilities.accessor<float, 1>();
    std::array<double, kinematics::kNumDiscreteActions> weights{};
    for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) weights[action] = p[action];
    // The safety monitor's verdict narrows the choice first; when it lets nothing through, the choice is left
    // to the shield (the monitor stops the vehicle anyway).
    std::array<bool, kinematics::kNumDiscreteActions> safety_allowed{};
    bool any_safety_allowed = false;
    for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
      safety_allowed[action] = SafetyAllows(input, action);
      any_safety_allowed = any_safety_allowed || safety_allowed[action];
    }
    if (!any_safety_allowed) safety_allowed.fill(true);
    if (shield_.has_value()) {
      const ShieldVerdict verdict =
          shield_->Check(input.obstacle_bounds != nullptr ? *input.obstacle_bounds : *input.ego);
      bool any_both = false;
      for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
        any_both = any_both || (verdict.allowed[action] && safety_allowed[action]);
      }
      int fallback = -1;
      double total = 0.0;
      for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
        // Where the shield and the monitor share no action, the choice is among the monitor's allowed ones.
        const bool allowed = safety_allowed[action] && (verdict.allowed[action] || !any_both);
        if (!allowed) weights[action] = 0.0;
        if (allowed && (fallback < 0 || verdict.margins_m[action] > verdict.margins_m[fallback])) fallback = action;
        total += weights[action];
      }
      // The policy gives the allowed actions (next to) no probability: take the one with the most room.
      if (!(total > kMinAllowedProbability)) return fallback;
    } else {
      for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
        if (!safety_allowed[action]) weights[action] = 0.0;
      }
    }
    double total = 0.0;
    for (double w : weights) total += w;
    double u = std::uniform_real_distribution<double>(0.0, total)(rng_);
    int last_possible = 0;
    for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
      if (weights[action] <= 0.0) continue;
      last_possible = action;
      u -= weights[action];
      if (u <= 0.0) return action;
    }
    return last_possible;
  }

  void Reset() override { rng_.seed(seed_); }
  std::string Name() const override { return "rl"; }

 private:
  PolicyNet network_;
  uint64_t seed_;
  std::mt19937_64 rng_;
  EgoImageOptions ego_;
  std::optional<ActionShield> shield_;
};

}  // namespace

std::string DefaultPolicyPath() { return std::string(RACKSCAN_EXPLORE_POLICY_DIR) + "/explore_policy.pt"; }

absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateRlPolicy(const std::string& path, uint64_t seed,
                                                                  const EgoImageOptions& ego,
                                                                  std::optional<ActionShieldOptions> shield) {
  if (ego.size_px != kPolicyImageSizePx || std::abs(ego.metres_per_pixel - kTrainedMetresPerPixel) > 1e-9) {
    return absl::InvalidArgumentError(absl::StrCat("the rl policy was trained on ", kPolicyImageSizePx, " px ego images of ",
                                                   kTrainedMetresPerPixel, " m; got ", ego.size_px, " px of ",
                                                   ego.metres_per_pixel, " m"));
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("no rl policy file at '", path, "'"));
  }
  std::optional<ActionShield> action_shield;
  if (shield.has_value()) {
    absl::StatusOr<ActionShield> created = ActionShield::Create(*shield);
    if (!created.ok()) return created.status();
    action_shield = *std::move(created);
  }
  PolicyNet network;
  try {
    torch::load(network, path);
  } catch (const c10::Error& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path, "' is not a weights file of the exploration network: ", e.what_without_backtrace()));
  }
  return std::make_unique<RlPolicy>(std::move(network), seed, ego, std::move(action_shield));
}

}  // namespace rackscan::navigation
