#include "services/inventory_mapping/tracking/linear_assignment.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace rackscan::tracking {
namespace {

// Rows <= cols. Adds the rows one at a time; for each, grows a shortest-path tree over the columns with
// reduced costs cost(i, j) - row_potential(i) - col_potential(j) >= 0 (Dijkstra on the residual graph)
// until it reaches a free column, then flips the alternating path and updates the potentials so all
// reduced costs stay non-negative. Column index 0 is a virtual column holding the row being added.
std::vector<int> SolveRowsNotMoreThanCols(const Eigen::MatrixXd& cost) {
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  std::vector<double> row_potential(rows + 1, 0.0);
  std::vector<double> col_potential(cols + 1, 0.0);
  // row_of_col[j] = the 1-based row assigned to 1-based column j, 0 = free.
  std::vector<int> row_of_col(cols + 1, 0);
  std::vector<int> previous_col(cols + 1, 0);
  std::vector<double> min_slack(cols + 1, kInfinity);
  std::vector<char> in_tree(cols + 1, 0);

  for (int new_row = 1; new_row <= rows; ++new_row) {
    row_of_col[0] = new_row;
    int current_col = 0;
    std::fill(min_slack.begin(), min_slack.end(), kInfinity);
    std::fill(in_tree.begin(), in_tree.end(), 0);
    do {
      in_tree[current_col] = 1;
      const int row = row_of_col[current_col];
      double delta = kInfinity;
      int next_col = 0;
      for (int col = 1; col <= cols; ++col) {
        if (in_tree[col]) continue;
        const double reduced = cost(row - 1, col - 1) - row_potential[row] - col_potential[col];
        if (reduced < min_slack[col]) {
          min_slack[col] = reduced;
          previous_col[col] = current_col;
        }
        if (min_slack[col] < delta) {
          delta = min_slack[col];
          next_col = col;
        }
      }
      for (int col = 0; col <= cols; ++col) {
        if (in_tree[col]) {
          row_potential[row_of_col[col]] += delta;
          col_potential[col] -= delta;
        } else {
          min_slack[col] -= delta;
        }
      }
      current_col = next_col;
    } while (row_of_col[current_col] != 0);
    // Flip the augmenting path back to the virtual column.
    do {
      const int previous = previous_col[current_col];
      row_of_col[current_col] = row_of_col[previous];
      current_col = previous;
    } while (current_col != 0);
  }

  std::vector<int> col_of_row(rows, -1);
  for (int col = 1; col <= cols; ++col) {
    if (row_of_col[col] != 0) col_of_row[row_of_col[col] - 1] = col - 1;
  }
  return col_of_row;
}

}  // namespace

absl::StatusOr<std::vector<int>> SolveMinCostAssignment(const Eigen::MatrixXd& cost) {
  if (!cost.allFinite()) {
    return absl::InvalidArgumentError("assignment cost matrix holds a NaN or infinite cost");
  }
  if (cost.rows() == 0 || cost.cols() == 0) return std::vector<int>(cost.rows(), -1);
  if (cost.rows() <= cost.cols()) return SolveRowsNotMoreThanCols(cost);
  const Eigen::MatrixXd transposed = cost.transpose();
  const std::vector<int> row_of_col = SolveRowsNotMoreThanCols(transposed);
  std::vector<int> col_of_row(cost.rows(), -1);
  for (int col = 0; col < static_cast<int>(row_of_col.size()); ++col) {
    if (row_of_col[col] >= 0) col_of_row[row_of_col[col]] = col;
  }
  return col_of_row;
}

absl::StatusOr<GatedAssignment> SolveGatedAssignment(const Eigen::MatrixXd& cost, double threshold) {
  if (!std::isfinite(threshold)) {
    return absl::InvalidArgumentError(absl::StrCat("assignment threshold must be finite, got ", threshold));
  }
  // Leaving a row and a column unmatched costs `threshold` in total, so a pair is worth matching only by
  // how much it undercuts the threshold. Clamping the gated costs at 0 makes "assigned at 0" the same as
  // "unmatched"; those assignments are dropped afterwards.
  const Eigen::MatrixXd gated = (cost.array() - threshold).min(0.0).matrix();
  absl::StatusOr<std::vector<int>> col_of_row = SolveMinCostAssignment(gated);
  if (!col_of_row.ok()) return col_of_row.status();

  GatedAssignment result;
  std::vector<char> col_matched(cost.cols(), 0);
  for (int row = 0; row < static_cast<int>(cost.rows()); ++row) {
    const int col = (*col_of_row)[row];
    if (col >= 0 && cost(row, col) < threshold) {
      result.matches.emplace_back(row, col);
      col_matched[col] = 1;
    } else {
      result.unmatched_rows.push_back(row);
    }
  }
  for (int col = 0; col < static_cast<int>(cost.cols()); ++col) {
    if (!col_matched[col]) result.unmatched_cols.push_back(col);
  }
  return result;
}

}  // namespace rackscan::tracking
