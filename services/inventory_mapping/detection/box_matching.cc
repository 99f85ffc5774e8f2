#include "services/inventory_mapping/detection/box_matching.h"

#include <algorithm>
#include <numeric>

namespace rackscan::detection {

double BoxIou(const Detection& a, const Detection& b) {
  const double width = std::min(a.x_max, b.x_max) - std::max(a.x_min, b.x_min);
  const double height = std::min(a.y_max, b.y_max) - std::max(a.y_min, b.y_min);
  if (!(width > 0.0 && height > 0.0)) return 0.0;
  const double intersection = width * height;
  const double area_a = static_cast<double>(a.Width()) * a.Height();
  const double area_b = static_cast<double>(b.Width()) * b.Height();
  const double union_area = area_a + area_b - intersection;
  return union_area > 0.0 ? intersection / union_area : 0.0;
}

double MatchResult::Precision() const {
  const int counted = true_positives + false_positives;
  return counted == 0 ? 1.0 : static_cast<double>(true_positives) / counted;
}

double MatchResult::Recall() const {
  const int truth = true_positives + false_negatives;
  return truth == 0 ? 1.0 : static_cast<double>(true_positives) / truth;
}

MatchResult MatchDetections(const std::vector<Detection>& detections, const std::vector<Detection>& truth,
                            const std::vector<Detection>& ignore_regions, double iou_threshold) {
  MatchResult result;
  result.matched_truth.assign(detections.size(), -1);
  std::vector<size_t> order(detections.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return detections[a].confidence > detections[b].confidence; });
  std::vector<bool> truth_taken(truth.size(), false);
  for (size_t d : order) {
    int best = -1;
    double best_iou = iou_threshold;
    for (size_t t = 0; t < truth.size(); ++t) {
      if (truth_taken[t]) continue;
      const double iou = BoxIou(detections[d], truth[t]);
      if (iou >= best_iou) {
        best = static_cast<int>(t);
        best_iou = iou;
      }
    }
    if (best >= 0) {
      truth_taken[best] = true;
      result.matched_truth[d] = best;
      ++result.true_positives;
      continue;
    }
    const bool in_ignore_region = std::any_of(ignore_regions.begin(), ignore_regions.end(), [&](const Detection& r) {
      return BoxIou(detections[d], r) >= iou_threshold;
    });
    if (in_ignore_region) {
      ++result.ignored;
    } else {
      ++result.false_positives;
    }
  }
  result.false_negatives = static_cast<int>(std::count(truth_taken.begin(), truth_taken.end(), false));
  return result;
}

}  // namespace rackscan::detection
