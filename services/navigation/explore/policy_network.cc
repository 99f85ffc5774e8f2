#include "services/navigation/explore/policy_network.h"

#include "common/kinematics/bicycle_model.h"

namespace rackscan::navigation {
namespace {

// Layer sizes: 64 px -> max-pool 2 -> 32 px (0.5 m cells, thin obstacles and the trajectory line survive the
// max) -> 16 px (kernel 3, stride 2) -> 8 px (kernel 3, stride 2). About 0.2 M multiply-adds per image, so
// that training fits a shared CPU and inference stays well under a millisecond.
constexpr int kInputPoolPx = 2;
constexpr int kConv1Channels = 16;
constexpr int kConv2Channels = 16;
constexpr int kConv2OutputPx = 8;
constexpr int kHiddenUnits = 64;
// Small initial policy logits keep the first policy close to uniform.
constexpr double kPolicyHeadInitScale = 0.01;

}  // namespace

PolicyNetImpl::PolicyNetImpl() {
  conv1_ = register_module(
      "conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(kPolicyImageChannels, kConv1Channels, 3).stride(2).padding(1)));
  conv2_ = register_module(
      "conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(kConv1Channels, kConv2Channels, 3).stride(2).padding(1)));
  hidden_ = register_module("hidden",
                            torch::nn::Linear(kConv2Channels * kConv2OutputPx * kConv2OutputPx + 1, kHiddenUnits));
  policy_head_ = register_module("policy", torch::nn::Linear(kHiddenUnits, kinematics::kNumDiscreteActions));
  value_head_ = register_module("value", torch::nn::Linear(kHiddenUnits, 1));
  torch::NoGradGuard no_grad;
  policy_head_->weight.mul_(kPolicyHeadInitScale);
  policy_head_->bias.zero_();
}

PolicyOutput PolicyNetImpl::forward(const torch::Tensor& image, const torch::Tensor& speed) {
  torch::Tensor x = torch::max_pool2d(image, kInputPoolPx);
  x = torch::relu(conv1_->forward(x));
  x = torch::relu(conv2_->forward(x));
  x = torch::cat({x.flatten(1), speed}, 1);
  x = torch::relu(hidden_->forward(x));
  return PolicyOutput{policy_head_->forward(x), value_head_->forward(x).squeeze(1)};
}

}  // namespace rackscan::navigation
