#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_MODEL_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_MODEL_H_

// The network of the builtin detector (libtorch), shared by the trainer and the detector: a small
// CenterNet-style fully convolutional net (strides 4 to 32, a top-down merge back to stride 4). Input: a 1x3x240x320 float tensor (RGB in [0, 1], normalised
// inside the net), the frame stretched to 320x240. Output: 1x5x60x80 at stride 4: channel 0 the centre
// heatmap logit, 1..2 log(box width, height in output cells), 3..4 the logit of the sub-cell centre offset
// (sigmoid -> [0, 1) of a cell).
//
// Weights file ("RSBD" format, little-endian): magic "RSBD", uint32 version, uint32 tensor count, then per
// tensor: uint32 name length, name bytes, uint32 rank, int64 dims, float32 data. Every parameter and buffer
// of the net must appear once with its exact shape.

#include <string>

#include <torch/torch.h>

#include "absl/status/status.h"

namespace rackscan::detection::builtin {

constexpr int kNetInputWidthPx = 320;
constexpr int kNetInputHeightPx = 240;
constexpr int kNetStridePx = 4;  // input pixels per output cell
constexpr int kNetOutputWidth = kNetInputWidthPx / kNetStridePx;
constexpr int kNetOutputHeight = kNetInputHeightPx / kNetStridePx;
constexpr int kHeatmapChannel = 0;
constexpr int kSizeChannel = 1;    // 2 channels: log(width), log(height), output cells
constexpr int kOffsetChannel = 3;  // 2 channels: x, y
constexpr int kNetOutputChannels = 5;

class BoxNetImpl : public torch::nn::Module {
 public:
  BoxNetImpl();
  // x: Bx3xHxW float RGB in [0, 1] with H = kNetInputHeightPx, W = kNetInputWidthPx.
  torch::Tensor forward(torch::Tensor x);

 private:
  torch::nn::Sequential stem_{nullptr};     // stride 4
  torch::nn::Sequential stage8_{nullptr};   // stride 8
  torch::nn::Sequential stage16_{nullptr};  // stride 16
  torch::nn::Sequential stage32_{nullptr};  // stride 32: the context of the largest (nearest) boxes
  torch::nn::Conv2d lateral32_{nullptr};
  torch::nn::Sequential merge16_{nullptr};
  torch::nn::Conv2d lateral16_{nullptr};
  torch::nn::Sequential merge8_{nullptr};
  torch::nn::Conv2d lateral8_{nullptr};
  torch::nn::Sequential merge4_{nullptr};
  torch::nn::Conv2d head_{nullptr};
};
TORCH_MODULE(BoxNet);

// Writes every parameter and buffer of `net` to `path`. INTERNAL when the file cannot be written.
absl::Status SaveBoxNetWeights(BoxNet& net, const std::string& path);

// Loads weights written by SaveBoxNetWeights into `net`. NOT_FOUND when the file does not exist;
// INVALID_ARGUMENT (naming the problem) when it is not an RSBD file, is truncated, or its tensors do not
// match the net (missing, extra or wrongly shaped tensors, non-finite values).
absl::Status LoadBoxNetWeights(const std::string& path, BoxNet& net);

}  // namespace rackscan::detection::builtin

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_MODEL_H_
