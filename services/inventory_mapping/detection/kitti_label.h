#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_KITTI_LABEL_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_KITTI_LABEL_H_

// Reader for KITTI object labels (label_2/*.txt): one object per line, 15 space-separated fields
// type truncated occluded alpha x1 y1 x2 y2 h w l x y z rotation_y (a 16th, score, in result files).
// Only what a 2D detector evaluation needs is kept.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {

struct KittiObject {
  std::string type;        // "Car", "Van", "Pedestrian", ..., "DontCare"
  float truncated = 0.0f;  // 0 (fully visible) .. 1 (fully truncated); -1 for DontCare
  int occluded = 0;        // 0 visible, 1 partly, 2 largely occluded, 3 unknown; -1 for DontCare
  // The 2D box in image pixels (left, top, right, bottom), as a Detection with confidence 1, class_id 0.
  Detection box;
};

// Parses a label file. NOT_FOUND if it cannot be read; INVALID_ARGUMENT naming the line for a line with
// fewer than 15 fields or unparsable numbers. Blank lines are skipped.
absl::StatusOr<std::vector<KittiObject>> ReadKittiLabels(const std::string& path);

// Parses label text (the contents of one file).
absl::StatusOr<std::vector<KittiObject>> ParseKittiLabels(const std::string& text);

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_KITTI_LABEL_H_
