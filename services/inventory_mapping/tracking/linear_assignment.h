#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_LINEAR_ASSIGNMENT_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_LINEAR_ASSIGNMENT_H_

// Optimal (minimum total cost) assignment between the rows and columns of a cost matrix, and the gated
// form ByteTrack uses: pairs whose cost is not below a threshold are never matched, and the matching that
// minimises the sum of matched costs plus `threshold` for every row-column pair left unmatched is chosen
// (what lap.lapjv(extend_cost=True, cost_limit=threshold) solves on the extended square matrix).

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace rackscan::tracking {

// For every row, the column assigned to it, or -1. With rows <= cols every row is assigned; with
// rows > cols every column is. Minimises the sum of assigned costs (the shortest augmenting path method
// with dual potentials, O(min^2 * max)). INVALID_ARGUMENT for a non-finite cost. An empty matrix (zero
// rows or zero columns) gives every row -1.
absl::StatusOr<std::vector<int>> SolveMinCostAssignment(const Eigen::MatrixXd& cost);

struct GatedAssignment {
  std::vector<std::pair<int, int>> matches;  // (row, col), rows ascending
  std::vector<int> unmatched_rows;           // ascending
  std::vector<int> unmatched_cols;           // ascending
};

// The matching that minimises sum(cost of matched pairs) + threshold * (number of unmatched rows + number
// of unmatched columns) / 2; equivalently the maximum-weight matching with weights threshold - cost over
// the pairs with cost < threshold. INVALID_ARGUMENT for a non-finite cost or threshold.
absl::StatusOr<GatedAssignment> SolveGatedAssignment(const Eigen::MatrixXd& cost, double threshold);

}  // namespace rackscan::tracking

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_LINEAR_ASSIGNMENT_H_
