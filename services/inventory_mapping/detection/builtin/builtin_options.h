#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_OPTIONS_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_OPTIONS_H_

// Options of the "builtin" detector backend (no libtorch in this header).

#include <string>

namespace rackscan::detection {

struct BuiltinDetectorOptions {
  // The RSBD weights file; empty = the shipped model, DefaultBuiltinWeightsPath() (builtin_detector.h).
  std::string weights_path;
  // A heatmap peak is a detection when its score (sigmoid of the heatmap logit, in [0, 1]) is at least this.
  float confidence_threshold = 0.35f;
  // Non-maximum suppression: of two detections overlapping with IoU above this, the weaker is dropped.
  float nms_iou_threshold = 0.5f;
  // At most this many detections per frame (highest confidence first).
  int max_detections = 100;
  // libtorch intra-op threads used by Detect() (the process-wide setting: torch::set_num_threads).
  int num_threads = 1;
};

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BUILTIN_OPTIONS_H_
