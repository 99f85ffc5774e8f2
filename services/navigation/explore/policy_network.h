#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_POLICY_NETWORK_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_POLICY_NETWORK_H_

// The actor-critic network of the rl exploration policy: a small CNN on the 3 x 64 x 64 ego image
// (services/navigation/ego_image.h) plus the normalised signed speed, with a policy head over the 15 discrete
// actions (logits) and a value head. Shared by the PPO trainer and the rl backend, so the weights file written
// by one loads in the other. Not thread-safe: one instance per thread.

#include <torch/torch.h>

namespace rackscan::navigation {

// The input the network was built for.
inline constexpr int kPolicyImageSizePx = 64;
inline constexpr int kPolicyImageChannels = 3;
// The speed input is speed_mps / kPolicySpeedScaleMps, about [-1, 1] for the discrete actions.
inline constexpr double kPolicySpeedScaleMps = 0.5;

struct PolicyOutput {
  torch::Tensor logits;  // [B, 15]
  torch::Tensor value;   // [B]
};

class PolicyNetImpl : public torch::nn::Module {
 public:
  PolicyNetImpl();
  // image: [B, 3, 64, 64] floats in {0, 1}; speed: [B, 1] normalised speed.
  PolicyOutput forward(const torch::Tensor& image, const torch::Tensor& speed);

 private:
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::Conv2d conv2_{nullptr};
  torch::nn::Linear hidden_{nullptr};
  torch::nn::Linear policy_head_{nullptr};
  torch::nn::Linear value_head_{nullptr};
};
TORCH_MODULE(PolicyNet);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_POLICY_NETWORK_H_
