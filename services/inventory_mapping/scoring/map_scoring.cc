#include "services/inventory_mapping/scoring/map_scoring.h"

#include <algorithm>

namespace rackscan::scoring {
namespace {

bool HeightBandsOverlap(const Cuboid& a, const Cuboid& b) {
  const double a_min = a.center_m.z() - a.size_m.z() / 2, a_max = a.center_m.z() + a.size_m.z() / 2;
  const double b_min = b.center_m.z() - b.size_m.z() / 2, b_max = b.center_m.z() + b.size_m.z() / 2;
  return a_min <= b_max && b_min <= a_max;
}

// Index of the nearest unclaimed truth box within the match radius, -1 when none; `nearest_claimed` is the
// nearest claimed one within the radius when there is no unclaimed one (else -1).
int MatchBox(const Cuboid& object, const std::vector<Cuboid>& truth, const std::vector<bool>& claimed,
             int* nearest_claimed) {
  int best = -1;
  int best_any = -1;
  double best_distance = kMatchRadiusM;
  double best_any_distance = kMatchRadiusM;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (!HeightBandsOverlap(object, truth[i])) continue;
    const double d = (object.center_m.head<2>() - truth[i].center_m.head<2>()).norm();
    if (d <= best_any_distance) {
      best_any_distance = d;
      best_any = static_cast<int>(i);
    }
    if (!claimed[i] && d <= best_distance) {
      best_distance = d;
      best = static_cast<int>(i);
    }
  }
  *nearest_claimed = best == -1 ? best_any : -1;
  return best;
}

}  // namespace

MapScore ScoreMap(const std::vector<ScoredObject>& counted, const std::vector<ScoredObject>& uncertain,
                  const std::vector<Cuboid>& truth) {
  MapScore score;
  score.matched.assign(truth.size(), false);
  score.truth_of_counted.assign(counted.size(), -1);
  score.claimed_truth_of_double_count.assign(counted.size(), -1);
  // Most confident first, so a weak duplicate is the one called a double count.
  std::vector<size_t> order(counted.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&counted](size_t a, size_t b) { return counted[a].confidence > counted[b].confidence; });
  for (const size_t index : order) {
    const ScoredObject& object = counted[index];
    ++score.counted;
    int nearest_claimed = -1;
    const int match = MatchBox(object.cuboid, truth, score.matched, &nearest_claimed);
    score.truth_of_counted[index] = match;
    score.claimed_truth_of_double_count[index] = nearest_claimed;
    if (match >= 0) {
      score.matched[match] = true;
      ++score.true_positives;
      score.position_error_sum_m += (object.cuboid.center_m.head<2>() - truth[match].center_m.head<2>()).norm();
    } else {
      ++score.false_positives;
      if (nearest_claimed >= 0) ++score.double_counts;
    }
  }
  std::vector<bool> claimed = score.matched;
  for (const ScoredObject& object : uncertain) {
    int nearest_claimed = -1;
    const int match = MatchBox(object.cuboid, truth, claimed, &nearest_claimed);
    if (match >= 0) {
      claimed[match] = true;
      ++score.uncertain_true;
    } else {
      ++score.uncertain_false;
    }
  }
  return score;
}

}  // namespace rackscan::scoring
