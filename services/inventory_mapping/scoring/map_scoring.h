#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_

// Scoring of an inventory map against ground-truth boxes, the one rule used by `rackscan-eval inventory`,
// `rackscan-eval score-map` and the demo's summary.
//
// Counted boxes are matched one to one to ground-truth boxes. A pair can match when the truth box's centre is
// within kMatchRadiusM of the counted box's in the floor plane and their height bands overlap. Of all one-to-one
// matchings over such pairs, the one with the most matches is taken, and among those the one with the least
// summed floor distance (an optimal assignment, not a greedy one: taking the boxes in some order lets one box
// claim a neighbour's truth box and leaves the neighbour's own object unmatched). A counted box left unmatched
// is a false positive; when some truth box is within its reach (they are then all claimed) it is also a double
// count. Uncertain areas are then matched the same way against the boxes left unclaimed (uncertain_true: they
// would be true positives if counted).

#include <cstdint>
#include <optional>
#include <vector>

#include "common/geometry.h"

namespace rackscan::scoring {

constexpr double kMatchRadiusM = 0.5;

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
  // count the nearest truth box within its reach (claimed by another counted box).
  std::vector<int> truth_of_counted;
  std::vector<int> claimed_truth_of_double_count;

  // Undefined (empty) for an empty map and without true positives: neither is a score of 0.
  std::optional<double> Precision() const {
    return counted > 0 ? std::optional<double>(static_cast<double>(true_positives) / counted) : std::nullopt;
  }
  std::optional<double> MeanPositionErrorM() const {
    return true_positives > 0 ? std::optional<double>(position_error_sum_m / true_positives) : std::nullopt;
  }
};

// `truth` in the world frame, z at the box centre. Deterministic: the same input gives the same matching.
MapScore ScoreMap(const std::vector<Cuboid>& counted, const std::vector<Cuboid>& uncertain,
                  const std::vector<Cuboid>& truth);

}  // namespace rackscan::scoring

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SCORING_MAP_SCORING_H_
