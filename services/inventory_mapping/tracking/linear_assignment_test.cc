#include "services/inventory_mapping/tracking/linear_assignment.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace rackscan::tracking {
namespace {

constexpr uint32_t kSeed = 20240611;

double AssignedCost(const Eigen::MatrixXd& cost, const std::vector<int>& col_of_row) {
  double total = 0.0;
  for (int row = 0; row < static_cast<int>(col_of_row.size()); ++row) {
    if (col_of_row[row] >= 0) total += cost(row, col_of_row[row]);
  }
  return total;
}

// Exhaustive minimum over all injective maps of the smaller side into the larger one.
double BruteForceMinimum(const Eigen::MatrixXd& cost) {
  const bool transpose = cost.rows() > cost.cols();
  const Eigen::MatrixXd c = transpose ? Eigen::MatrixXd(cost.transpose()) : cost;
  std::vector<int> cols(c.cols());
  std::iota(cols.begin(), cols.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    double total = 0.0;
    for (int row = 0; row < c.rows(); ++row) total += c(row, cols[row]);
    best = std::min(best, total);
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

bool IsInjective(const std::vector<int>& col_of_row) {
  std::vector<int> used;
  for (const int col : col_of_row) {
    if (col < 0) continue;
    if (std::find(used.begin(), used.end(), col) != used.end()) return false;
    used.push_back(col);
  }
  return true;
}

TEST(LinearAssignmentTest, FindsTheOptimumOfRandomSquareAndRectangularMatrices) {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::uniform_int_distribution<int> size(1, 6);
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::MatrixXd cost(size(rng), size(rng));
    for (int i = 0; i < cost.size(); ++i) cost.data()[i] = uniform(rng);
    absl::StatusOr<std::vector<int>> col_of_row = SolveMinCostAssignment(cost);
    ASSERT_TRUE(col_of_row.ok()) << col_of_row.status();
    ASSERT_EQ(col_of_row->size(), static_cast<size_t>(cost.rows()));
    EXPECT_TRUE(IsInjective(*col_of_row));
    const int assigned =
        static_cast<int>(std::count_if(col_of_row->begin(), col_of_row->end(), [](int col) { return col >= 0; }));
    EXPECT_EQ(assigned, std::min(cost.rows(), cost.cols()));
    EXPECT_NEAR(AssignedCost(cost, *col_of_row), BruteForceMinimum(cost), 1e-12) << "trial " << trial;
  }
}

TEST(LinearAssignmentTest, PrefersTheGlobalOptimumOverTheGreedyChoice) {
  // Greedy takes (0,0) = 1 and is then forced into (1,1) = 10; the optimum is 2 + 3.
  Eigen::MatrixXd cost(2, 2);
  cost << 1, 2, 3, 10;
  absl::StatusOr<std::vector<int>> col_of_row = SolveMinCostAssignment(cost);
  ASSERT_TRUE(col_of_row.ok());
  EXPECT_EQ(*col_of_row, (std::vector<int>{1, 0}));
}

TEST(LinearAssignmentTest, GatedAssignmentLeavesPairsAtOrAboveTheThresholdUnmatched) {
  Eigen::MatrixXd cost(3, 2);
  cost << 0.1, 0.9,  //
      0.95, 0.85,    //
      0.3, 0.2;
  absl::StatusOr<GatedAssignment> result = SolveGatedAssignment(cost, 0.8);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->matches, (std::vector<std::pair<int, int>>{{0, 0}, {2, 1}}));
  EXPECT_EQ(result->unmatched_rows, std::vector<int>{1});
  EXPECT_TRUE(result->unmatched_cols.empty());
}

TEST(LinearAssignmentTest, GatedAssignmentMaximisesTheTotalMarginUnderTheThreshold) {
  // Each matched pair gains threshold - cost. {(0,0), (1,1)} gains 0.3 + 0.3 = 0.6; (0,1) alone gains 0.7
  // ((1,0) is above the threshold), so the single strong pair wins.
  Eigen::MatrixXd cost(2, 2);
  cost << 0.5, 0.1,  //
      0.9, 0.5;
  absl::StatusOr<GatedAssignment> result = SolveGatedAssignment(cost, 0.8);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->matches, (std::vector<std::pair<int, int>>{{0, 1}}));
  EXPECT_EQ(result->unmatched_rows, std::vector<int>{1});
  EXPECT_EQ(result->unmatched_cols, std::vector<int>{0});

  // Here {(0,0), (1,1)} gains 0.7 + 0.7 = 1.4 against 0.75 for (0,1) alone.
  cost << 0.1, 0.05,  //
      0.9, 0.1;
  result = SolveGatedAssignment(cost, 0.8);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->matches, (std::vector<std::pair<int, int>>{{0, 0}, {1, 1}}));
}

// The best sum of (cost - threshold) over all partial matchings, rows taken in order.
double BruteForceGatedMinimum(const Eigen::MatrixXd& cost, double threshold, int row, std::vector<char>& used) {
  if (row == cost.rows()) return 0.0;
  double best = BruteForceGatedMinimum(cost, threshold, row + 1, used);  // row left unmatched
  for (int col = 0; col < cost.cols(); ++col) {
    if (used[col]) continue;
    used[col] = 1;
    best = std::min(best, cost(row, col) - threshold + BruteForceGatedMinimum(cost, threshold, row + 1, used));
    used[col] = 0;
  }
  return best;
}

TEST(LinearAssignmentTest, GatedAssignmentFindsTheOptimumOfRandomMatrices) {
  std::mt19937 rng(kSeed + 1);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::uniform_int_distribution<int> size(0, 5);
  constexpr double kThreshold = 0.6;
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::MatrixXd cost(size(rng), size(rng));
    for (int i = 0; i < cost.size(); ++i) cost.data()[i] = uniform(rng);
    absl::StatusOr<GatedAssignment> result = SolveGatedAssignment(cost, kThreshold);
    ASSERT_TRUE(result.ok()) << result.status();
    double total = 0.0;
    for (const auto& [row, col] : result->matches) {
      EXPECT_LT(cost(row, col), kThreshold);
      total += cost(row, col) - kThreshold;
    }
    EXPECT_EQ(result->matches.size() + result->unmatched_rows.size(), static_cast<size_t>(cost.rows()));
    EXPECT_EQ(result->matches.size() + result->unmatched_cols.size(), static_cast<size_t>(cost.cols()));
    std::vector<char> used(cost.cols(), 0);
    EXPECT_NEAR(total, BruteForceGatedMinimum(cost, kThreshold, 0, used), 1e-12) << "trial " << trial;
  }
}

TEST(LinearAssignmentTest, EmptyMatricesLeaveEverythingUnmatched) {
  absl::StatusOr<GatedAssignment> result = SolveGatedAssignment(Eigen::MatrixXd(0, 3), 0.8);
  ASSERT_TRUE(result.ok());
  EXPECT_TRUE(result->matches.empty());
  EXPECT_EQ(result->unmatched_cols, (std::vector<int>{0, 1, 2}));
  result = SolveGatedAssignment(Eigen::MatrixXd(2, 0), 0.8);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->unmatched_rows, (std::vector<int>{0, 1}));
}

TEST(LinearAssignmentTest, RejectsNonFiniteCostsAndThresholds) {
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(2, 2);
  cost(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(SolveMinCostAssignment(cost).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SolveGatedAssignment(Eigen::MatrixXd::Zero(2, 2), std::numeric_limits<double>::infinity()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::tracking
