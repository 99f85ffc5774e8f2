#include "services/inventory_mapping/map/statistical_outlier_removal.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rackscan::mapping {
namespace {

// Cell edge over the expected k-neighbour radius: larger cells, fewer second rings.
constexpr double kCellScale = 1.2;
// Bounds that keep the grid small and the cells non-degenerate (metres, square metres, cells).
constexpr double kMinCellM = 1e-4;
constexpr double kMinAreaM2 = 1e-8;
constexpr double kMaxCellsPerAxis = 256.0;

}  // namespace

std::vector<int> StatisticalOutlierInliers(const std::vector<Eigen::Vector3f>& points, int mean_k,
                                           double stddev_multiplier) {
  const int n = static_cast<int>(points.size());
  std::vector<int> kept(n);
  std::iota(kept.begin(), kept.end(), 0);
  const int k = std::min(mean_k, n - 1);
  if (n < 2 || k < 1) return kept;

  // Neighbours through a 2D grid over the two widest axes (a detection is mostly one face, thin along the
  // third). The cell edge is about the expected k-neighbour radius; a query searches a block of
  // (2r + 1)^2 cells around its own, which is exact once the k-th distance found is at most r cells.
  Eigen::Vector3f low = points[0];
  Eigen::Vector3f high = points[0];
  for (const Eigen::Vector3f& point : points) {
    low = low.cwiseMin(point);
    high = high.cwiseMax(point);
  }
  const Eigen::Vector3f extent = high - low;
  int thin_axis = 0;
  extent.minCoeff(&thin_axis);
  const int axis_u = thin_axis == 0 ? 1 : 0;
  const int axis_v = thin_axis == 2 ? 1 : 2;
  const double area = std::max(static_cast<double>(extent[axis_u]) * extent[axis_v], kMinAreaM2);
  double cell = kCellScale * std::sqrt(area * k / (M_PI * n));
  cell = std::max({cell, static_cast<double>(extent[axis_u]) / kMaxCellsPerAxis,
                   static_cast<double>(extent[axis_v]) / kMaxCellsPerAxis, kMinCellM});
  const int cells_u = static_cast<int>(extent[axis_u] / cell) + 1;
  const int cells_v = static_cast<int>(extent[axis_v] / cell) + 1;
  std::vector<int> cell_of(n);
  std::vector<int> cell_start(cells_u * cells_v + 1, 0);
  auto cell_coordinates = [&](const Eigen::Vector3f& point, int* cu, int* cv) {
    *cu = std::min(cells_u - 1, static_cast<int>((point[axis_u] - low[axis_u]) / cell));
    *cv = std::min(cells_v - 1, static_cast<int>((point[axis_v] - low[axis_v]) / cell));
  };
  for (int i = 0; i < n; ++i) {
    int cu = 0, cv = 0;
    cell_coordinates(points[i], &cu, &cv);
    cell_of[i] = cu * cells_v + cv;
    ++cell_start[cell_of[i] + 1];
  }
  for (size_t c = 1; c < cell_start.size(); ++c) cell_start[c] += cell_start[c - 1];
  // The points in cell order: the cells v0..v1 of one row u are one contiguous run.
  std::vector<int> cell_points(n);
  std::vector<int> slot_of(n);
  {
    std::vector<int> fill(cell_start.begin(), cell_start.end() - 1);
    for (int i = 0; i < n; ++i) {
      slot_of[i] = fill[cell_of[i]]++;
      cell_points[slot_of[i]] = i;
    }
  }
  std::vector<Eigen::Vector3f> by_cell(n);
  for (int slot = 0; slot < n; ++slot) by_cell[slot] = points[cell_points[slot]];

  // float, as pcl::StatisticalOutlierRemoval stores it, so both agree at the threshold.
  std::vector<float> mean_distance(n);
  // The k smallest squared distances seen, ascending (insertion into a short sorted array: after the first
  // few candidates most are rejected by one comparison).
  std::vector<float> best(k);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f query = points[i];
    const int own_slot = slot_of[i];
    int cu = 0, cv = 0;
    cell_coordinates(query, &cu, &cv);
    const int max_ring = std::max(cells_u, cells_v);
    int found = 0;
    for (int ring = 1;; ++ring) {
      found = 0;
      const int v_first = std::max(0, cv - ring);
      const int v_last = std::min(cells_v - 1, cv + ring);
      for (int u = std::max(0, cu - ring); u <= std::min(cells_u - 1, cu + ring); ++u) {
        const int slot_end = cell_start[u * cells_v + v_last + 1];
        for (int slot = cell_start[u * cells_v + v_first]; slot < slot_end; ++slot) {
          if (slot == own_slot) continue;
          const float squared_distance = (by_cell[slot] - query).squaredNorm();
          if (found == k && squared_distance >= best[k - 1]) continue;
          int position = found < k ? found++ : k - 1;
          while (position > 0 && best[position - 1] > squared_distance) {
            best[position] = best[position - 1];
            --position;
          }
          best[position] = squared_distance;
        }
      }
      const double reach = ring * cell;
      if (ring >= max_ring || (found == k && best[k - 1] <= reach * reach)) break;
    }
    double sum = 0.0;
    for (int j = 0; j < found; ++j) sum += std::sqrt(static_cast<double>(best[j]));
    mean_distance[i] = static_cast<float>(sum / k);
  }

  double sum = 0.0;
  double squared_sum = 0.0;
  for (const float distance : mean_distance) {
    sum += distance;
    squared_sum += distance * distance;
  }
  const double mean = sum / n;
  const double variance = (squared_sum - sum * sum / n) / (n - 1);
  const double threshold = mean + stddev_multiplier * std::sqrt(std::max(0.0, variance));
  kept.clear();
  for (int i = 0; i < n; ++i) {
    if (mean_distance[i] <= threshold) kept.push_back(i);
  }
  return kept;
}

}  // namespace rackscan::mapping
