#include "services/inventory_mapping/scoring/map_scoring.h"

#include <Eigen/Core>
#include <algorithm>
#include <numeric>

#include "services/inventory_mapping/tracking/linear_assignment.h"

namespace rackscan::scoring {
namespace {

bool HeightBandsOverlap(const Cuboid& a, const Cuboid& b) {
  const double a_min = a.center_m.z() - a.size_m.z() / 2, a_max = a.center_m.z() + a.size_m.z() / 2;
  const double b_min = b.center_m.z() - b.size_m.z() / 2, b_max = b.center_m.z() + b.size_m.z() / 2;
  return a_min <= b_max && b_min <= a_max;
}

double FloorDistanceM(const Cuboid& a, const Cuboid& b) {
  return (a.center_m.head<2>() - b.center_m.head<2>()).norm();
}

bool CanMatch(const Cuboid& object, const Cuboid& truth_box) {
  return HeightBandsOverlap(object, truth_box) && FloorDistanceM(object, truth_box) <= kMatchRadiusM;
}

int FindRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// For every object, the truth box it is matched to or -1: the most matches among the pairs that CanMatch,
// and among those the least summed floor distance. Truth boxes with available[i] false take no match.
// Solved per connected component of the match graph, so a large map costs what its dense clusters cost.
std::vector<int> AssignOneToOne(const std::vector<Cuboid>& objects, const std::vector<Cuboid>& truth,
                                const std::vector<bool>& available) {
  const int object_count = static_cast<int>(objects.size());
  const int truth_count = static_cast<int>(truth.size());
  // Union-find over objects (0..object_count-1) and truth boxes (object_count..).
  std::vector<int> parent(object_count + truth_count);
  std::iota(parent.begin(), parent.end(), 0);
  for (int o = 0; o < object_count; ++o) {
    for (int t = 0; t < truth_count; ++t) {
      if (!available[t] || !CanMatch(objects[o], truth[t])) continue;
      parent[FindRoot(parent, o)] = FindRoot(parent, object_count + t);
    }
  }
  std::vector<std::vector<int>> component_objects(parent.size()), component_truth(parent.size());
  for (int o = 0; o < object_count; ++o) component_objects[FindRoot(parent, o)].push_back(o);
  for (int t = 0; t < truth_count; ++t) component_truth[FindRoot(parent, object_count + t)].push_back(t);

  std::vector<int> assignment(object_count, -1);
  for (size_t root = 0; root < parent.size(); ++root) {
    const std::vector<int>& rows = component_objects[root];
    const std::vector<int>& cols = component_truth[root];
    if (rows.empty() || cols.empty()) continue;
    // Every match is worth `gate` minus its distance. With gate above kMatchRadiusM * (pairs + 1), one match
    // more outweighs any difference in distance, so the count comes first and the distance second.
    const double gate = kMatchRadiusM * (static_cast<double>(std::min(rows.size(), cols.size())) + 2.0);
    Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(rows.size(), cols.size(), gate);
    for (size_t r = 0; r < rows.size(); ++r) {
      for (size_t c = 0; c < cols.size(); ++c) {
        if (CanMatch(objects[rows[r]], truth[cols[c]])) cost(r, c) = FloorDistanceM(objects[rows[r]], truth[cols[c]]);
      }
    }
    // The costs are finite by construction, so the solver cannot refuse them.
    const absl::StatusOr<tracking::GatedAssignment> solved = tracking::SolveGatedAssignment(cost, gate);
    for (const auto& [r, c] : solved.value().matches) assignment[rows[r]] = cols[c];
  }
  return assignment;
}

// The nearest truth box within the radius whose height band overlaps, -1 when there is none.
int NearestMatchable(const Cuboid& object, const std::vector<Cuboid>& truth) {
  int nearest = -1;
  double nearest_distance = kMatchRadiusM;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (!CanMatch(object, truth[i])) continue;
    const double d = FloorDistanceM(object, truth[i]);
    if (d <= nearest_distance) {
      nearest_distance = d;
      nearest = static_cast<int>(i);
    }
  }
  return nearest;
}

}  // namespace

MapScore ScoreMap(const std::vector<Cuboid>& counted, const std::vector<Cuboid>& uncertain,
                  const std::vector<Cuboid>& truth) {
  MapScore score;
  score.counted = static_cast<int64_t>(counted.size());
  score.matched.assign(truth.size(), false);
  score.claimed_truth_of_double_count.assign(counted.size(), -1);
  score.truth_of_counted = AssignOneToOne(counted, truth, std::vector<bool>(truth.size(), true));
  for (size_t i = 0; i < counted.size(); ++i) {
    const int match = score.truth_of_counted[i];
    if (match < 0) continue;
    score.matched[match] = true;
    ++score.true_positives;
    score.position_error_sum_m += FloorDistanceM(counted[i], truth[match]);
  }
  for (size_t i = 0; i < counted.size(); ++i) {
    if (score.truth_of_counted[i] >= 0) continue;
    ++score.false_positives;
    // With the most matches, every truth box within an unmatched box's reach is claimed: it is a double count.
    const int nearest = NearestMatchable(counted[i], truth);
    score.claimed_truth_of_double_count[i] = nearest;
    if (nearest >= 0) ++score.double_counts;
  }
  std::vector<bool> unclaimed(truth.size());
  for (size_t i = 0; i < truth.size(); ++i) unclaimed[i] = !score.matched[i];
  const std::vector<int> uncertain_matches = AssignOneToOne(uncertain, truth, unclaimed);
  for (const int match : uncertain_matches) (match >= 0 ? score.uncertain_true : score.uncertain_false) += 1;
  return score;
}

}  // namespace rackscan::scoring
