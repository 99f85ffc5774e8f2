#include "services/inventory_mapping/detection/builtin/box_decoding.h"

#include <algorithm>
#include <cmath>

#include "services/inventory_mapping/detection/builtin/builtin_model.h"

namespace rackscan::detection::builtin {
namespace {

constexpr int kPeakWindow = 3;  // cells: a peak is the maximum of its 3x3 neighbourhood
// Decoded log-sizes are clamped to this (output cells) so a wild value cannot overflow exp().
constexpr float kMaxLogSizeCells = 6.0f;

float Sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

float Iou(const Detection& a, const Detection& b) {
  const float iw = std::min(a.x_max, b.x_max) - std::max(a.x_min, b.x_min);
  const float ih = std::min(a.y_max, b.y_max) - std::max(a.y_min, b.y_min);
  if (iw <= 0.0f || ih <= 0.0f) return 0.0f;
  const float inter = iw * ih;
  const float uni = a.Width() * a.Height() + b.Width() * b.Height() - inter;
  return uni > 0.0f ? inter / uni : 0.0f;
}

}  // namespace

std::vector<Detection> NonMaximumSuppression(std::vector<Detection> detections, float iou_threshold) {
  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) { return a.confidence > b.confidence; });
  std::vector<Detection> kept;
  for (const Detection& d : detections) {
    bool suppressed = false;
    for (const Detection& k : kept) {
      if (Iou(d, k) > iou_threshold) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(d);
  }
  return kept;
}

std::vector<Detection> DecodeBoxes(const torch::Tensor& output, const DecodeOptions& options) {
  const torch::Tensor out = output.detach().to(torch::kFloat32).contiguous();
  const int64_t rows = out.size(2);
  const int64_t cols = out.size(3);
  const torch::Tensor score = torch::sigmoid(out.select(1, kHeatmapChannel).unsqueeze(1));  // 1x1xHxW
  const torch::Tensor pooled =
      torch::max_pool2d(score, {kPeakWindow, kPeakWindow}, {1, 1}, {kPeakWindow / 2, kPeakWindow / 2});
  const torch::Tensor peaks = (score == pooled) & (score >= options.confidence_threshold);
  const torch::Tensor indices = torch::nonzero(peaks.view({rows * cols})).view({-1});
  const auto index = indices.accessor<int64_t, 1>();
  const torch::Tensor plane = out[0];
  const auto values = plane.accessor<float, 3>();
  const auto scores = score.accessor<float, 4>();
  const float scale_x = static_cast<float>(options.image_width_px) / static_cast<float>(cols);
  const float scale_y = static_cast<float>(options.image_height_px) / static_cast<float>(rows);
  const float max_x = static_cast<float>(options.image_width_px);
  const float max_y = static_cast<float>(options.image_height_px);
  std::vector<Detection> detections;
  detections.reserve(static_cast<size_t>(index.size(0)));
  for (int64_t i = 0; i < index.size(0); ++i) {
    const int64_t r = index[i] / cols;
    const int64_t c = index[i] % cols;
    const float cx = (static_cast<float>(c) + Sigmoid(values[kOffsetChannel][r][c])) * scale_x;
    const float cy = (static_cast<float>(r) + Sigmoid(values[kOffsetChannel + 1][r][c])) * scale_y;
    const float w = std::exp(std::min(values[kSizeChannel][r][c], kMaxLogSizeCells)) * scale_x;
    const float h = std::exp(std::min(values[kSizeChannel + 1][r][c], kMaxLogSizeCells)) * scale_y;
    Detection d;
    d.x_min = std::clamp(cx - 0.5f * w, 0.0f, max_x);
    d.x_max = std::clamp(cx + 0.5f * w, 0.0f, max_x);
    d.y_min = std::clamp(cy - 0.5f * h, 0.0f, max_y);
    d.y_max = std::clamp(cy + 0.5f * h, 0.0f, max_y);
    d.confidence = scores[0][0][r][c];
    d.class_id = 0;
    if (d.Width() > 0.0f && d.Height() > 0.0f) detections.push_back(d);
  }
  std::vector<Detection> kept = NonMaximumSuppression(std::move(detections), options.nms_iou_threshold);
  if (static_cast<int>(kept.size()) > options.max_detections) kept.resize(static_cast<size_t>(options.max_detections));
  return kept;
}

}  // namespace rackscan::detection::builtin
