#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_

// Scoring of an inventory map against ground-truth boxes, the one rule used by `rackscan-eval inventory`,
// `rackscan-eval score-map` and the demo's summary.
//
// Counted boxes, most confident first, are matched one to one to ground-truth boxes: the nearest unclaimed
// truth box whose centre is within kMatchRadiusM in the floor plane and whose height band overlaps. A counted
// box with no such box is a false positive; when the nearest truth box within the radius was already claimed
// it is also a double count. Uncertain areas are then matched the same way against the boxes left unclaimed
// (uncertain_true: they would be true positives if counted).

#include <cstdint>
#include <vector>

#include "common/geometry.h"

namespace rackscan::scoring {

constexpr double kMatchRadiusM = 0.5;

struct ScoredObject {
  Cuboid cuboid;
  double confidence = 0.0;
};

struct MapScore {
  int64_t counted = 0;
  int64_t true_positives = 0;
  int64_t false_positives = 0;
  int64_t double_counts = 0;
  int64_t uncertain_true = 0;
  int64_t uncertain_false = 0;
  double position_error_sum_m = 0.0;  // floor-plane centre distance summed over the true positives
  // matched[i]: truth box i was matched by a counted box.
  std::vector<bool> matched;
  // Per counted box, in the input order: the truth box it matched (-1 for a false positive), and for a double
  // count the truth box within the radius that another counted box had claimed.
  std::vector<int> truth_of_counted;
  std::vector<int> claimed_truth_of_double_count;

  double Precision() const { return counted > 0 ? static_cast<double>(true_positives) / counted : 0.0; }
  double MeanPositionErrorM() const { return true_positives > 0 ? position_error_sum_m / true_positives : 0.0; }
};

// `truth` in the world frame, z at the box centre. Deterministic (ties keep input order).
MapScore ScoreMap(const std::vector<ScoredObject>& counted, const std::vector<ScoredObject>& uncertain,
                  const std::vector<Cuboid>& truth);

}  // namespace rackscan::scoring

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_
