#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BOX_MATCHING_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BOX_MATCHING_H_

// Scoring 2D detections against ground-truth boxes: precision and recall at an IoU threshold.

#include <vector>

#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {

// Intersection over union of two boxes (pixels); 0 when either has no area.
double BoxIou(const Detection& a, const Detection& b);

struct MatchResult {
  int true_positives = 0;
  int false_positives = 0;
  int false_negatives = 0;
  // Detections that matched no ground truth but overlap an ignore region; counted as neither.
  int ignored = 0;
  // For each detection (in the order given), the index of the ground-truth box it matched, or -1.
  std::vector<int> matched_truth;

  // TP / (TP + FP); 1 when there are no counted detections.
  double Precision() const;
  // TP / (TP + FN); 1 when there is no ground truth.
  double Recall() const;
};

// Greedy matching as in the PASCAL VOC / KITTI evaluations: detections in descending confidence each take
// the unmatched ground-truth box of highest IoU, if that IoU >= iou_threshold. An unmatched detection whose
// IoU with an ignore region (e.g. KITTI DontCare) is >= iou_threshold is ignored rather than a false
// positive. Class ids are not compared: pass the boxes of one class.
MatchResult MatchDetections(const std::vector<Detection>& detections, const std::vector<Detection>& truth,
                            const std::vector<Detection>& ignore_regions, double iou_threshold);

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BOX_MATCHING_H_
