#include "services/inventory_mapping/map/statistical_outlier_removal.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

namespace rackscan::mapping {
namespace {

// Cell edge over the expected k-neighbour radius: larger cells, fewer second rings.
constexpr double kCellScale = 2.0;
// Bounds that keep the cells non-degenerate (metres, square metres).
constexpr double kMinCellM = 1e-4;
constexpr double kMinAreaM2 = 1e-8;
// The cell edge halves while a point's cell holds, on average over the points, more than this many times k
// points (a coarse first guess: background behind the face inflates the cloud's extent), at most
// kMaxRefinements times.
constexpr double kMaxOccupancyOverK = 2.0;
constexpr int kMaxRefinements = 8;
// Cell coordinates are packed into 21 bits each.
constexpr int kCoordinateBits = 21;
constexpr int64_t kMaxCoordinate = (int64_t{1} << kCoordinateBits) - 1;
// The cell-skipping bound is shrunk by this fraction of the cloud's largest coordinate (metres per metre):
// far above float rounding (6e-8), far below any point spacing.
constexpr double kPruneSlackRelative = 1e-5;

// The occupied cells of a sparse 3D grid: points grouped by cell, and an open-addressing table from packed
// cell coordinates to the run of points in that cell. Built in linear time: the cells are numbered in the
// order their first point comes, and each cell's points keep their input order. The neighbour distances do not
// depend on that order, so neither does anything computed from them.
class SparseGrid {
 public:
  SparseGrid(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& low, double cell)
      : low_(low), cell_(cell), inverse_cell_(1.0 / cell) {
    const int n = static_cast<int>(points.size());
    size_t capacity = 16;
    while (capacity < 2 * static_cast<size_t>(n)) capacity *= 2;  // at most n cells: load at most 1/2
    table_.assign(capacity, -1);
    std::vector<int> cell_of(n);
    std::vector<int> cell_size;
    for (int i = 0; i < n; ++i) {
      const uint64_t key = Key(Coordinates(points[i]));
      size_t h = Hash(key) & (capacity - 1);
      while (table_[h] >= 0 && cell_keys_[static_cast<size_t>(table_[h])] != key) h = (h + 1) & (capacity - 1);
      if (table_[h] < 0) {
        table_[h] = static_cast<int>(cell_keys_.size());
        cell_keys_.push_back(key);
        cell_size.push_back(0);
      }
      cell_of[i] = table_[h];
      ++cell_size[static_cast<size_t>(table_[h])];
    }
    cell_begin_.resize(cell_keys_.size() + 1);
    cell_begin_[0] = 0;
    for (size_t c = 0; c < cell_keys_.size(); ++c) cell_begin_[c + 1] = cell_begin_[c] + cell_size[c];
    std::vector<int> next_slot(cell_begin_.begin(), cell_begin_.end() - 1);
    sorted_points_.resize(n);
    original_of_.resize(n);
    for (int i = 0; i < n; ++i) {
      const int slot = next_slot[static_cast<size_t>(cell_of[i])]++;
      sorted_points_[slot] = points[i];
      original_of_[slot] = i;
    }
  }

  Eigen::Array3i Coordinates(const Eigen::Vector3f& point) const {
    const Eigen::Array3d scaled = ((point - low_).cast<double>() * inverse_cell_).array().floor();
    return scaled.min(static_cast<double>(kMaxCoordinate)).max(0.0).cast<int>();
  }
  static uint64_t Key(const Eigen::Array3i& c) {
    return (static_cast<uint64_t>(c.x()) << (2 * kCoordinateBits)) | (static_cast<uint64_t>(c.y()) << kCoordinateBits) |
           static_cast<uint64_t>(c.z());
  }
  static Eigen::Array3i Unpack(uint64_t key) {
    return Eigen::Array3i(static_cast<int>(key >> (2 * kCoordinateBits)),
                          static_cast<int>((key >> kCoordinateBits) & kMaxCoordinate),
                          static_cast<int>(key & kMaxCoordinate));
  }
  // Index of the occupied cell, -1 when the cell is empty.
  int Find(uint64_t key) const {
    const size_t mask = table_.size() - 1;
    for (size_t h = Hash(key) & mask;; h = (h + 1) & mask) {
      if (table_[h] < 0) return -1;
      if (cell_keys_[static_cast<size_t>(table_[h])] == key) return table_[h];
    }
  }

  double cell() const { return cell_; }
  size_t occupied_cells() const { return cell_keys_.size(); }
  uint64_t cell_key(size_t c) const { return cell_keys_[c]; }
  int begin(size_t c) const { return cell_begin_[c]; }
  int end(size_t c) const { return cell_begin_[c + 1]; }
  int original_of(int slot) const { return original_of_[slot]; }
  const Eigen::Vector3f& sorted_point(int slot) const { return sorted_points_[slot]; }
  // Mean over the points of the number of points in their cell.
  double PointWeightedOccupancy() const {
    double sum = 0.0;
    for (size_t c = 0; c < cell_keys_.size(); ++c) sum += static_cast<double>(end(c) - begin(c)) * (end(c) - begin(c));
    return sum / static_cast<double>(sorted_points_.size());
  }

 private:
  static size_t Hash(uint64_t key) { return static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> 17); }

  Eigen::Vector3f low_;
  double cell_;
  double inverse_cell_;
  std::vector<Eigen::Vector3f> sorted_points_;
  std::vector<int> original_of_;
  std::vector<uint64_t> cell_keys_;
  std::vector<int> cell_begin_;
  std::vector<int> table_;
};

}  // namespace

std::vector<int> StatisticalOutlierInliers(const std::vector<Eigen::Vector3f>& points, int mean_k,
                                           double stddev_multiplier) {
  const int n = static_cast<int>(points.size());
  std::vector<int> kept(n);
  std::iota(kept.begin(), kept.end(), 0);
  const int k = std::min(mean_k, n - 1);
  if (n < 2 || k < 1) return kept;

  // Neighbours through a sparse 3D grid. A detection is mostly one face, so the first cell edge is about the
  // expected k-neighbour radius of n points spread over the area of the cloud's two widest axes; it is
  // refined while the cells are crowded (background behind the face inflates that area). A query searches
  // the block of (2r + 1)^3 cells around its own, which is exact once the k-th distance found is at most r
  // cells.
  Eigen::Vector3f low = points[0];
  Eigen::Vector3f high = points[0];
  for (const Eigen::Vector3f& point : points) {
    low = low.cwiseMin(point);
    high = high.cwiseMax(point);
  }
  const Eigen::Vector3d extent = (high - low).cast<double>();
  int thin_axis = 0;
  extent.minCoeff(&thin_axis);
  const double area = std::max(extent[(thin_axis + 1) % 3] * extent[(thin_axis + 2) % 3], kMinAreaM2);
  const double max_extent = extent.maxCoeff();
  double cell = std::max({kCellScale * std::sqrt(area * k / (M_PI * n)), kMinCellM,
                          max_extent / static_cast<double>(kMaxCoordinate)});
  SparseGrid grid(points, low, cell);
  for (int refinement = 0; refinement < kMaxRefinements; ++refinement) {
    const double finer = 0.5 * grid.cell();
    if (grid.PointWeightedOccupancy() <= kMaxOccupancyOverK * k || finer < kMinCellM ||
        max_extent / finer > static_cast<double>(kMaxCoordinate)) {
      break;
    }
    grid = SparseGrid(points, low, finer);
  }
  cell = grid.cell();

  // float, as pcl::StatisticalOutlierRemoval stores it, so both agree at the threshold.
  std::vector<float> mean_distance(n);
  // The k smallest squared distances seen, ascending (insertion into a short sorted array: after the first
  // few candidates most are rejected by one comparison).
  std::vector<float> best(k);
  int found = 0;
  const auto visit_cell = [&](size_t c, int own_slot, const Eigen::Vector3f& query) {
    for (int slot = grid.begin(c); slot < grid.end(c); ++slot) {
      if (slot == own_slot) continue;
      const float squared_distance = (grid.sorted_point(slot) - query).squaredNorm();
      if (found == k && squared_distance >= best[k - 1]) continue;
      int position = found < k ? found++ : k - 1;
      while (position > 0 && best[position - 1] > squared_distance) {
        best[position] = best[position - 1];
        --position;
      }
      best[position] = squared_distance;
    }
  };
  // A cell none of whose points can be nearer than the k-th distance found is skipped; the query's own cell
  // goes first, so that bound is tight early. The bound is the distance from the query to the cell's box,
  // shrunk by a slack so that rounding (points in float, cells computed in double) never skips a cell
  // that holds a nearer point: the k distances found are exactly those of the full search.
  const double prune_slack_m =
      kPruneSlackRelative * (std::max(low.cwiseAbs().maxCoeff(), high.cwiseAbs().maxCoeff()) + cell);
  const auto visit_cell_unless_farther = [&](size_t c, const Eigen::Array3i& coordinates, int own_slot,
                                             const Eigen::Vector3f& query) {
    if (found == k) {
      const Eigen::Array3d cell_low = low.cast<double>().array() + coordinates.cast<double>() * cell;
      const Eigen::Array3d q = query.cast<double>().array();
      const Eigen::Array3d gap =
          ((cell_low - q).max(q - (cell_low + cell)) - prune_slack_m).max(0.0);
      if (gap.matrix().squaredNorm() > static_cast<double>(best[k - 1])) return;
    }
    visit_cell(c, own_slot, query);
  };
  const double max_ring = max_extent / cell + 1.0;
  // The queries go cell by cell, so the occupied cells of the first block (ring 1) are looked up once per
  // cell, not once per point, and their points are copied once into contiguous coordinate arrays: most
  // queries are settled by the first block, and a loop over it computes every distance without branches.
  std::vector<std::pair<int, Eigen::Array3i>> first_block;
  std::vector<float> block_x;
  std::vector<float> block_y;
  std::vector<float> block_z;
  std::vector<float> block_distance;
  for (size_t query_cell = 0; query_cell < grid.occupied_cells(); ++query_cell) {
    const Eigen::Array3i centre = SparseGrid::Unpack(grid.cell_key(query_cell));
    first_block.clear();
    const Eigen::Array3i block_first = (centre - 1).max(0);
    const Eigen::Array3i block_last = (centre + 1).min(static_cast<int>(kMaxCoordinate));
    for (int x = block_first.x(); x <= block_last.x(); ++x) {
      for (int y = block_first.y(); y <= block_last.y(); ++y) {
        for (int z = block_first.z(); z <= block_last.z(); ++z) {
          const Eigen::Array3i coordinates(x, y, z);
          const int c = grid.Find(SparseGrid::Key(coordinates));
          if (c >= 0 && c != static_cast<int>(query_cell)) first_block.emplace_back(c, coordinates);
        }
      }
    }
    // The block's points, the query cell's first (so a query's own point is at its slot's offset).
    block_x.clear();
    block_y.clear();
    block_z.clear();
    const auto append_cell = [&](size_t c) {
      for (int slot = grid.begin(c); slot < grid.end(c); ++slot) {
        const Eigen::Vector3f& point = grid.sorted_point(slot);
        block_x.push_back(point.x());
        block_y.push_back(point.y());
        block_z.push_back(point.z());
      }
    };
    append_cell(query_cell);
    for (const auto& [c, coordinates] : first_block) append_cell(static_cast<size_t>(c));
    const int block_size = static_cast<int>(block_x.size());
    block_distance.resize(block_x.size());
    const double first_reach = cell;
    for (int own_slot = grid.begin(query_cell); own_slot < grid.end(query_cell); ++own_slot) {
      const Eigen::Vector3f query = grid.sorted_point(own_slot);
      {
        const float qx = query.x();
        const float qy = query.y();
        const float qz = query.z();
        for (int j = 0; j < block_size; ++j) {
          const float dx = block_x[j] - qx;
          const float dy = block_y[j] - qy;
          const float dz = block_z[j] - qz;
          block_distance[j] = dx * dx + dy * dy + dz * dz;
        }
        block_distance[own_slot - grid.begin(query_cell)] = std::numeric_limits<float>::infinity();
        // Insertion as in visit_cell, with the k-th distance kept in a register: most candidates fail one
        // comparison.
        found = 0;
        float bound = std::numeric_limits<float>::infinity();
        for (int j = 0; j < block_size; ++j) {
          const float squared_distance = block_distance[j];
          if (squared_distance >= bound) continue;
          int position = found < k ? found++ : k - 1;
          while (position > 0 && best[position - 1] > squared_distance) {
            best[position] = best[position - 1];
            --position;
          }
          best[position] = squared_distance;
          if (found == k) bound = best[k - 1];
        }
      }
      // Settled by the first block when the k-th distance is within it; otherwise the rings below search again.
      const bool settled = found == k && best[k - 1] <= first_reach * first_reach;
      for (int ring = 1; !settled;) {
        found = 0;
        visit_cell(query_cell, own_slot, query);
        if (ring == 1) {
          for (const auto& [c, coordinates] : first_block) {
            visit_cell_unless_farther(static_cast<size_t>(c), coordinates, own_slot, query);
          }
        } else if (std::pow(2.0 * ring + 1.0, 3) > static_cast<double>(grid.occupied_cells())) {
          // A large block: walk the occupied cells instead of the block's.
          for (size_t c = 0; c < grid.occupied_cells(); ++c) {
            const Eigen::Array3i coordinates = SparseGrid::Unpack(grid.cell_key(c));
            if (c != query_cell && ((coordinates - centre).abs() <= ring).all()) {
              visit_cell_unless_farther(c, coordinates, own_slot, query);
            }
          }
        } else {
          const Eigen::Array3i first = (centre - ring).max(0);
          const Eigen::Array3i last = (centre + ring).min(static_cast<int>(kMaxCoordinate));
          for (int x = first.x(); x <= last.x(); ++x) {
            for (int y = first.y(); y <= last.y(); ++y) {
              for (int z = first.z(); z <= last.z(); ++z) {
                const Eigen::Array3i coordinates(x, y, z);
                const int c = grid.Find(SparseGrid::Key(coordinates));
                if (c >= 0 && c != static_cast<int>(query_cell)) {
                  visit_cell_unless_farther(static_cast<size_t>(c), coordinates, own_slot, query);
                }
              }
            }
          }
        }
        const double reach = ring * cell;
        if (ring >= max_ring || (found == k && best[k - 1] <= reach * reach)) break;
        // The next block that can settle the query: the k-th distance found bounds the ring needed; with
        // fewer than k found (an isolated point) the block doubles.
        const int needed = found == k ? static_cast<int>(std::ceil(std::sqrt(best[k - 1]) / cell)) : 2 * ring;
        ring = static_cast<int>(std::min(std::ceil(max_ring), static_cast<double>(std::max(ring + 1, needed))));
      }
      double sum = 0.0;
      for (int j = 0; j < found; ++j) sum += std::sqrt(static_cast<double>(best[j]));
      mean_distance[grid.original_of(own_slot)] = static_cast<float>(sum / k);
    }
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
