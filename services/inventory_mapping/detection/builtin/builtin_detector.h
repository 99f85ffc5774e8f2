#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_DETECTOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_DETECTOR_H_

// The "builtin" backend: the learned single-class box detector shipped with the repo (builtin/model/), a
// small CenterNet-style net trained on simulator renders by rackscan-train-detector. Any image size is
// accepted; it is stretched to the net input (320x240) and boxes come back in the given image's pixels,
// class_id 0, confidence = the heatmap peak score in [0, 1]. Trained on 640x480 simulator frames.

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/builtin/builtin_options.h"
#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {

// The shipped weights: services/inventory_mapping/detection/builtin/model/box_detector.rsbd in the source
// tree this binary was built from (a compile definition).
std::string DefaultBuiltinWeightsPath();

class BuiltinDetector : public BoxDetector {
 public:
  // Loads the weights (options.weights_path, or the default). NOT_FOUND for a missing file,
  // INVALID_ARGUMENT for a malformed one or bad options. Sets torch::set_num_threads(options.num_threads).
  static absl::StatusOr<std::unique_ptr<BuiltinDetector>> Create(const BuiltinDetectorOptions& options);
  ~BuiltinDetector() override;

  absl::StatusOr<std::vector<Detection>> Detect(const cv::Mat& bgr) override;
  std::string Name() const override;

 private:
  struct Impl;
  explicit BuiltinDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_DETECTOR_H_
