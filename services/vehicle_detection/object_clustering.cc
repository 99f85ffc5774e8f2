#include "services/vehicle_detection/object_clustering.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rackscan::vehicle_detection {

ObjectClusterer::ObjectClusterer(const ClusteringOptions& options) : options_(options) {
  grid_size_ = 2 * static_cast<int>(std::ceil(options_.max_range_m / options_.cell_size_m)) + 1;
  const size_t cells = static_cast<size_t>(grid_size_) * grid_size_;
  cell_stamp_.assign(cells, 0);
  cell_slot_.assign(cells, -1);
}

std::vector<ClusteredObject> ObjectClusterer::Cluster(const PointCloud& cloud, const GroundSegmentation& ground) {
  ++stamp_;
  if (stamp_ == 0) {  // Wrapped: reset the stamps once every 2^32 calls.
    std::fill(cell_stamp_.begin(), cell_stamp_.end(), 0);
    stamp_ = 1;
  }
  const int half = grid_size_ / 2;
  const double cells_per_m = 1.0 / options_.cell_size_m;

  // Occupied cells in compact order, with their points bucketed by a counting sort.
  std::vector<int32_t> cell_index;  // Compact slot -> grid index.
  std::vector<int32_t> slot_of_point(cloud.points.size(), -1);
  std::vector<int32_t> slot_count;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    if (ground.labels[i] != PointLabel::kObstacle) continue;
    const int cx = static_cast<int>(std::floor(cloud.points[i].x * cells_per_m)) + half;
    const int cy = static_cast<int>(std::floor(cloud.points[i].y * cells_per_m)) + half;
    if (cx < 0 || cy < 0 || cx >= grid_size_ || cy >= grid_size_) continue;
    const int32_t index = cy * grid_size_ + cx;
    if (cell_stamp_[index] != stamp_) {
      cell_stamp_[index] = stamp_;
      cell_slot_[index] = static_cast<int32_t>(cell_index.size());
      cell_index.push_back(index);
      slot_count.push_back(0);
    }
    slot_of_point[i] = cell_slot_[index];
    ++slot_count[cell_slot_[index]];
  }
  const size_t num_slots = cell_index.size();
  std::vector<int32_t> slot_begin(num_slots + 1, 0);
  for (size_t s = 0; s < num_slots; ++s) slot_begin[s + 1] = slot_begin[s] + slot_count[s];
  std::vector<int32_t> bucketed(slot_begin.back());
  std::vector<int32_t> fill(slot_begin.begin(), slot_begin.end() - 1);
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    if (slot_of_point[i] >= 0) bucketed[fill[slot_of_point[i]]++] = static_cast<int32_t>(i);
  }

  // 8-connected components by breadth-first search over the occupied cells.
  std::vector<int32_t> component(num_slots, -1);
  std::vector<int32_t> queue;
  std::vector<ClusteredObject> objects;
  for (size_t seed = 0; seed < num_slots; ++seed) {
    if (component[seed] >= 0) continue;
    const int32_t id = static_cast<int32_t>(objects.size());
    ClusteredObject object;
    queue.clear();
    queue.push_back(static_cast<int32_t>(seed));
    component[seed] = id;
    for (size_t head = 0; head < queue.size(); ++head) {
      const int32_t slot = queue[head];
      for (int32_t k = slot_begin[slot]; k < slot_begin[slot + 1]; ++k) object.point_indices.push_back(bucketed[k]);
      const int cx = cell_index[slot] % grid_size_;
      const int cy = cell_index[slot] / grid_size_;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = cx + dx;
          const int ny = cy + dy;
          if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= grid_size_ || ny >= grid_size_) continue;
          const int32_t neighbour = ny * grid_size_ + nx;
          if (cell_stamp_[neighbour] != stamp_) continue;
          const int32_t neighbour_slot = cell_slot_[neighbour];
          if (component[neighbour_slot] >= 0) continue;
          component[neighbour_slot] = id;
          queue.push_back(neighbour_slot);
        }
      }
    }
    if (static_cast<int>(object.point_indices.size()) < options_.min_points) {
      continue;  // The id is not reused: `component` only marks cells as visited.
    }
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    object.min_height_m = std::numeric_limits<float>::infinity();
    object.max_height_m = -std::numeric_limits<float>::infinity();
    for (int index : object.point_indices) {
      const Eigen::Vector2d xy(cloud.points[index].x, cloud.points[index].y);
      sum += xy;
      object.extent_m.extend(xy);
      object.min_height_m = std::min(object.min_height_m, ground.height_above_ground_m[index]);
      object.max_height_m = std::max(object.max_height_m, ground.height_above_ground_m[index]);
    }
    object.centroid_m = sum / static_cast<double>(object.point_indices.size());
    objects.push_back(std::move(object));
  }
  return objects;
}

}  // namespace rackscan::vehicle_detection
