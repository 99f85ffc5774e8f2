#include "services/inventory_mapping/detection/builtin/builtin_detector.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <torch/torch.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "services/inventory_mapping/detection/builtin/box_decoding.h"
#include "services/inventory_mapping/detection/builtin/builtin_model.h"

#ifndef RACKSCAN_BUILTIN_DETECTOR_MODEL_DIR
#error "RACKSCAN_BUILTIN_DETECTOR_MODEL_DIR must name the folder of the shipped weights"
#endif

namespace rackscan::detection {

namespace {
constexpr char kDefaultWeightsFile[] = "box_detector.rsbd";
}  // namespace

std::string DefaultBuiltinWeightsPath() {
  return (std::filesystem::path(RACKSCAN_BUILTIN_DETECTOR_MODEL_DIR) / kDefaultWeightsFile).string();
}

struct BuiltinDetector::Impl {
  BuiltinDetectorOptions options;
  builtin::BoxNet net;
};

BuiltinDetector::BuiltinDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BuiltinDetector::~BuiltinDetector() = default;

absl::StatusOr<std::unique_ptr<BuiltinDetector>> BuiltinDetector::Create(const BuiltinDetectorOptions& options) {
  if (!(options.confidence_threshold > 0.0f && options.confidence_threshold < 1.0f)) {
    return absl::InvalidArgumentError("builtin confidence_threshold must be in (0, 1)");
  }
  if (!(options.nms_iou_threshold > 0.0f && options.nms_iou_threshold <= 1.0f)) {
    return absl::InvalidArgumentError("builtin nms_iou_threshold must be in (0, 1]");
  }
  if (options.max_detections < 1) return absl::InvalidArgumentError("builtin max_detections must be >= 1");
  if (options.num_threads < 1) return absl::InvalidArgumentError("builtin num_threads must be >= 1");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  if (impl->options.weights_path.empty()) impl->options.weights_path = DefaultBuiltinWeightsPath();
  try {
    torch::set_num_threads(options.num_threads);
    impl->net = builtin::BoxNet();
    if (absl::Status status = builtin::LoadBoxNetWeights(impl->options.weights_path, impl->net); !status.ok()) {
      return status;
    }
    impl->net->eval();
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("builtin detector: cannot build the net: ", e.what()));
  }
  return std::unique_ptr<BuiltinDetector>(new BuiltinDetector(std::move(impl)));
}

absl::StatusOr<std::vector<Detection>> BuiltinDetector::Detect(const cv::Mat& bgr) {
  if (bgr.empty()) return absl::InvalidArgumentError("builtin detector: empty image");
  if (bgr.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        absl::StrCat("builtin detector: expected an 8-bit 3-channel BGR image (CV_8UC3), got type ", bgr.type(),
                     " with ", bgr.channels(), " channels"));
  }
  try {
    cv::Mat resized;
    cv::resize(bgr, resized, cv::Size(builtin::kNetInputWidthPx, builtin::kNetInputHeightPx), 0, 0, cv::INTER_AREA);
    cv::cvtColor(resized, resized, cv::COLOR_BGR2RGB);
    torch::NoGradGuard no_grad;
    const torch::Tensor input = torch::from_blob(resized.data, {1, resized.rows, resized.cols, 3}, torch::kUInt8)
                                    .permute({0, 3, 1, 2})
                                    .to(torch::kFloat32)
                                    .div_(255.0);
    const torch::Tensor output = impl_->net->forward(input);
    builtin::DecodeOptions decode;
    decode.confidence_threshold = impl_->options.confidence_threshold;
    decode.nms_iou_threshold = impl_->options.nms_iou_threshold;
    decode.max_detections = impl_->options.max_detections;
    decode.image_width_px = bgr.cols;
    decode.image_height_px = bgr.rows;
    return builtin::DecodeBoxes(output, decode);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("builtin detector: inference failed: ", e.what()));
  }
}

std::string BuiltinDetector::Name() const {
  return absl::StrCat("builtin(centernet-lite ", builtin::kNetInputWidthPx, "x", builtin::kNetInputHeightPx, ", ",
                      std::filesystem::path(impl_->options.weights_path).filename().string(), ")");
}

}  // namespace rackscan::detection
