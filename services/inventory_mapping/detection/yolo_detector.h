#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_DETECTOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_DETECTOR_H_

// The `yolo` backend: a user-trained YOLO box detector run with OpenCV DNN (CPU) — the paper's path, where
// the user brings their own detector. Loads YOLOv5 / YOLOv7 (decoded or raw heads) / YOLOv8 ONNX exports
// and Darknet cfg + weights; see YoloOutputLayout for how each output layout is decoded.

#include <memory>
#include <opencv2/core/mat.hpp>
#include <opencv2/dnn.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/detector.h"
#include "services/inventory_mapping/detection/yolo_options.h"

namespace rackscan::detection {

// The map between original image pixels and network-input pixels: input = image * scale + pad.
// With letterboxing scale_x == scale_y and the padding centres the image; without it pad is 0.
struct LetterboxTransform {
  double scale_x = 1.0;
  double scale_y = 1.0;
  double pad_x_px = 0.0;
  double pad_y_px = 0.0;
  // Size of the resized image inside the input (before padding).
  int resized_width_px = 0;
  int resized_height_px = 0;

  double ToImageX(double input_x_px) const { return (input_x_px - pad_x_px) / scale_x; }
  double ToImageY(double input_y_px) const { return (input_y_px - pad_y_px) / scale_y; }
};

// The transform for an image_width x image_height image into an input_width x input_height network input
// (all in pixels, all > 0). With `letterbox` the aspect ratio is kept and the padding split evenly between
// both sides (the odd pixel goes right / bottom), as the YOLOv5/v7/v8 tools do.
LetterboxTransform ComputeLetterbox(int image_width_px, int image_height_px, int input_width_px, int input_height_px,
                                    bool letterbox);

class YoloDetector : public BoxDetector {
 public:
  // Loads the model, runs one warm-up pass on a blank input to check that the model runs at the configured
  // input size, and resolves the output layout (YoloOutputLayout::kAuto). Errors: INVALID_ARGUMENT for bad
  // options, NOT_FOUND for missing files, INVALID_ARGUMENT for a model that does not load, does not run at
  // the input size or whose outputs do not match the layout.
  static absl::StatusOr<std::unique_ptr<YoloDetector>> Create(const YoloDetectorOptions& options);

  // See BoxDetector::Detect(). Not thread-safe (the network keeps its buffers between calls).
  absl::StatusOr<std::vector<Detection>> Detect(const cv::Mat& bgr) override;
  std::string Name() const override;

  // The layout in use (never kAuto after Create()).
  YoloOutputLayout layout() const { return layout_; }
  int input_width_px() const { return input_width_px_; }
  int input_height_px() const { return input_height_px_; }
  // Whether images are letterboxed (resolved from ResizeMode::kAuto) or stretched.
  bool letterbox() const { return letterbox_; }

 private:
  YoloDetector(const YoloDetectorOptions& options, cv::dnn::Net net, int input_width_px, int input_height_px,
               bool letterbox);

  // Runs the network on a prepared blob; INVALID_ARGUMENT carrying OpenCV's message on failure.
  absl::StatusOr<std::vector<cv::Mat>> Forward(const cv::Mat& blob);

  YoloDetectorOptions options_;
  cv::dnn::Net net_;
  std::vector<std::string> output_names_;
  int input_width_px_;
  int input_height_px_;
  bool letterbox_;
  YoloOutputLayout layout_ = YoloOutputLayout::kAuto;
};

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_DETECTOR_H_
