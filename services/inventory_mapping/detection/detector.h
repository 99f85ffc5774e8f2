#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_DETECTOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_DETECTOR_H_

// The one 2D box detector interface of inventory_mapping (paper III.D) and the factory that picks a backend
// by name. Backends: "yolo" (OpenCV DNN: YOLOv5/v7/v8 ONNX exports and Darknet cfg + weights). The issue
// also plans "builtin" (a learned single-class detector) and "oracle" (degraded ground truth, evaluation
// only); each will add its options struct to DetectorOptions and one branch to CreateDetector().

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/builtin/builtin_options.h"
#include "services/inventory_mapping/detection/yolo_options.h"

namespace rackscan::detection {

// One detected box, axis-aligned, in pixels of the image given to Detect() (x right, y down, origin at the
// top-left corner of the top-left pixel), clipped to the image: 0 <= x_min <= x_max <= cols, same for y.
struct Detection {
  float x_min = 0.0f;
  float y_min = 0.0f;
  float x_max = 0.0f;
  float y_max = 0.0f;
  // In [0, 1]; what it means depends on the backend (for yolo see YoloOutputLayout).
  float confidence = 0.0f;
  // The backend's class id (e.g. COCO ids for a COCO model: 2 = car).
  int class_id = 0;

  float Width() const { return x_max - x_min; }
  float Height() const { return y_max - y_min; }
};

// A 2D box detector. Create one with CreateDetector(). Detect() may keep internal state (network buffers),
// so one instance must not be used from several threads at once; create one per thread instead.
class BoxDetector {
 public:
  BoxDetector() = default;
  BoxDetector(const BoxDetector&) = delete;
  BoxDetector& operator=(const BoxDetector&) = delete;
  virtual ~BoxDetector() = default;

  // Detects boxes in an 8-bit, 3-channel BGR image (CV_8UC3) of any size. Returns the boxes sorted by
  // descending confidence. INVALID_ARGUMENT for an empty image or another type / channel count;
  // INTERNAL if the backend fails on a valid image.
  virtual absl::StatusOr<std::vector<Detection>> Detect(const cv::Mat& bgr) = 0;

  // The backend name plus what it runs, e.g. "yolo(darknet, yolo-fastest-1.1.weights, 320x320 stretch)".
  virtual std::string Name() const = 0;
};

// Which backend to create and its options. Only the options of the chosen backend are read.
struct DetectorOptions {
  // One of KnownDetectorBackends().
  std::string backend = "yolo";
  YoloDetectorOptions yolo;
  BuiltinDetectorOptions builtin;
};

// The backend names CreateDetector() accepts, in a stable order.
std::vector<std::string> KnownDetectorBackends();

// Creates the backend named by options.backend. INVALID_ARGUMENT for an unknown name (the message lists the
// known ones) or bad options; NOT_FOUND for missing model files; INVALID_ARGUMENT for a model file that
// does not load or whose outputs cannot be decoded.
absl::StatusOr<std::unique_ptr<BoxDetector>> CreateDetector(const DetectorOptions& options);

// Parses the command-line form of a detector choice:
//   "yolo:MODEL.onnx"            an ONNX export (layout auto-detected);
//   "yolo:CFG:WEIGHTS"           Darknet cfg + weights;
//   "builtin"                    the shipped learned detector (builtin/model/box_detector.rsbd);
//   "builtin:WEIGHTS.rsbd"       the builtin net with other weights (rackscan-train-detector).
// The other options keep their defaults. INVALID_ARGUMENT (listing the known forms) for anything else.
absl::StatusOr<DetectorOptions> ParseDetectorSpec(const std::string& spec);

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_DETECTOR_H_
