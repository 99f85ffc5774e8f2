#include "services/vehicle_detection/virtual_scan.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr int kNoBin = std::numeric_limits<int>::max();

}  // namespace

VirtualScan::VirtualScan(const VirtualScanOptions& options, BinState initial_state, VirtualScan* recycled)
    : options_(options), segments_per_rad_(options.num_segments / (2.0 * M_PI)) {
  if (recycled != nullptr) {
    states_ = std::move(recycled->states_);
    object_of_bin_ = std::move(recycled->object_of_bin_);
    nearest_range_m_ = std::move(recycled->nearest_range_m_);
    observed_bins_ = std::move(recycled->observed_bins_);
    floor_range_m_ = std::move(recycled->floor_range_m_);
    marked_bins_ = std::move(recycled->marked_bins_);
    shadows_ = std::move(recycled->shadows_);
    shadow_begin_ = std::move(recycled->shadow_begin_);
    segment_directions_ = std::move(recycled->segment_directions_);
    marked_bins_.clear();
    shadows_.clear();
    segment_directions_.clear();
  }
  const size_t num_cells = static_cast<size_t>(options.num_segments) * options.num_bins;
  states_.assign(num_cells, initial_state);
  object_of_bin_.assign(num_cells, -1);
  nearest_range_m_.assign(options.num_segments, std::numeric_limits<float>::infinity());
  observed_bins_.assign(options.num_segments, 0);
  floor_range_m_.assign(options.num_segments, std::numeric_limits<float>::infinity());
  shadow_begin_.assign(options.num_segments + 1, 0);
  segment_directions_.reserve(options.num_segments);
  for (int segment = 0; segment < options.num_segments; ++segment) {
    const double azimuth = SegmentAzimuthRad(segment);
    segment_directions_.emplace_back(std::cos(azimuth), std::sin(azimuth));
  }
}

void VirtualScan::Mark(int segment, int bin, BinState state, int32_t object) {
  const size_t index = Index(segment, bin);
  if (state > states_[index]) states_[index] = state;
  if (state == BinState::kOccupied && object_of_bin_[index] < 0) object_of_bin_[index] = object;
}

int VirtualScan::SegmentOf(double azimuth_rad) const {
  double shifted = azimuth_rad + M_PI;
  // atan2's range needs no wrapping; this is the hot path (every point of a scan).
  if (!(shifted >= 0.0 && shifted < 2.0 * M_PI)) shifted -= 2.0 * M_PI * std::floor(shifted / (2.0 * M_PI));
  const int segment = static_cast<int>(shifted * segments_per_rad_);
  return std::clamp(segment, 0, options_.num_segments - 1);
}

double VirtualScan::SegmentAzimuthRad(int segment) const {
  return -M_PI + (segment + 0.5) * 2.0 * M_PI / options_.num_segments;
}

Eigen::Vector2d VirtualScan::BinCenter(int segment, int bin) const {
  return (bin + 0.5) * options_.bin_size_m * segment_directions_[segment];
}

bool VirtualScan::Locate(const Eigen::Vector2d& point_vehicle_m, int* segment, int* bin) const {
  const double range = point_vehicle_m.norm();
  // Tested before the conversion to int, which is undefined for ranges beyond INT_MAX bins (a pose that jumps
  // by 4e8 m put a bin centre there) and for NaN.
  if (!(range < options_.num_bins * options_.bin_size_m)) return false;
  const int b = std::min(static_cast<int>(range / options_.bin_size_m), options_.num_bins - 1);
  *segment = SegmentOf(FastAtan2(static_cast<float>(point_vehicle_m.y()), static_cast<float>(point_vehicle_m.x())));
  *bin = b;
  return true;
}

BinState VirtualScan::StateAt(const Eigen::Vector2d& point_vehicle_m) const {
  int segment = 0;
  int bin = 0;
  if (!Locate(point_vehicle_m, &segment, &bin)) return BinState::kUnknown;
  return state(segment, bin);
}

int VirtualScan::CountBins(BinState state) const {
  return static_cast<int>(std::count(states_.begin(), states_.end(), state));
}

absl::StatusOr<VirtualScan> VirtualScan::Build(const PointCloud& cloud, const GroundSegmentation& ground,
                                               const std::vector<ClusteredObject>& objects,
                                               const VirtualScanOptions& options, double lidar_height_m,
                                               VirtualScan* recycled) {
  if (options.num_segments <= 0 || options.num_bins <= 0 || !(options.bin_size_m > 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat("virtual scan needs positive segments, bins and bin size, got ",
                                                   options.num_segments, " x ", options.num_bins, " x ",
                                                   options.bin_size_m, " m"));
  }
  if (ground.range_m.size() != cloud.points.size()) {
    return absl::InvalidArgumentError("ground segmentation does not belong to this cloud (sizes differ)");
  }
  // The improved scan: every bin that no object marks is free (Fig. 2b); the original sets every bin below.
  VirtualScan scan(options, options.type == VirtualScanType::kImproved ? BinState::kFree : BinState::kUnknown,
                   recycled);
  const int num_segments = options.num_segments;
  const int num_bins = options.num_bins;
  const double bins_per_m = 1.0 / options.bin_size_m;
  auto bin_of = [&](int point) { return static_cast<int>(ground.range_m[point] * bins_per_m); };

  // Every return at vehicle height counts, also those that ground segmentation ignores for their range (their
  // height is 0 there): the ray passed through every bin before it, past the grid's end for a far one.
  for (size_t point = 0; point < cloud.points.size(); ++point) {
    if (ground.height_above_ground_m[point] > options.observation_height_m) continue;
    const int bin = std::min(bin_of(static_cast<int>(point)), num_bins - 1);
    const int segment = scan.SegmentOf(ground.azimuth_rad[point]);
    int& observed = scan.observed_bins_[segment];
    observed = std::max(observed, bin + 1);
    float& floor = scan.floor_range_m_[segment];
    if (ground.labels[point] == PointLabel::kGround) {
      floor = std::min(floor, ground.range_m[point]);
    } else if (ground.labels[point] == PointLabel::kObstacle && lidar_height_m > 0.0 &&
               ground.height_above_ground_m[point] < lidar_height_m) {
      const double reach_m =
          ground.range_m[point] * lidar_height_m / (lidar_height_m - ground.height_above_ground_m[point]);
      floor = std::min(floor, static_cast<float>(reach_m));
    }
  }
  const float nearest_floor_m = *std::min_element(scan.floor_range_m_.begin(), scan.floor_range_m_.end());
  for (float& floor : scan.floor_range_m_) {
    if (!std::isfinite(floor)) floor = nearest_floor_m;
  }

  // Per object: b_min, b_max and the nearest occupied bin of each covered segment.
  struct SegmentNearest {
    int segment;
    int nearest_bin;  // b_j
    float top_height_m;
    float shadow_descent;  // the smallest beam descent over the object's returns (Shadow), kNoShadow for none
  };
  struct Span {
    int bmin = kNoBin;
    int bmax = -1;
    std::vector<SegmentNearest> segment_nearest;
  };
  std::vector<Span> spans(objects.size());
  std::vector<int> nearest_of_segment(num_segments, kNoBin);
  std::vector<float> top_of_segment(num_segments, 0.0f);
  constexpr float kNoShadow = std::numeric_limits<float>::infinity();
  std::vector<float> descent_of_segment(num_segments, kNoShadow);
  std::vector<int> nearest_object_of_segment(num_segments, -1);
  std::vector<int> touched;
  for (size_t o = 0; o < objects.size(); ++o) {
    Span& span = spans[o];
    touched.clear();
    for (int point : objects[o].point_indices) {
      const int bin = bin_of(point);
      if (bin >= num_bins) continue;
      const int segment = scan.SegmentOf(ground.azimuth_rad[point]);
      span.bmin = std::min(span.bmin, bin);
      span.bmax = std::max(span.bmax, bin);
      if (nearest_of_segment[segment] == kNoBin) touched.push_back(segment);
      nearest_of_segment[segment] = std::min(nearest_of_segment[segment], bin);
      const float height_m = ground.height_above_ground_m[point];
      top_of_segment[segment] = std::max(top_of_segment[segment], height_m);
      if (lidar_height_m > 0.0 && height_m < lidar_height_m && ground.range_m[point] > 0.0f) {
        descent_of_segment[segment] = std::min(
            descent_of_segment[segment], static_cast<float>((lidar_height_m - height_m) / ground.range_m[point]));
      }
      if (ground.range_m[point] < scan.nearest_range_m_[segment]) {
        scan.nearest_range_m_[segment] = ground.range_m[point];
        nearest_object_of_segment[segment] = static_cast<int>(o);
      }
    }
    std::sort(touched.begin(), touched.end());
    for (int segment : touched) {
      // An object reaching the lidar's height in the segment casts no shadow there (see Shadow).
      const float shadow_descent = top_of_segment[segment] < lidar_height_m ? descent_of_segment[segment] : kNoShadow;
      span.segment_nearest.push_back(
          SegmentNearest{segment, nearest_of_segment[segment], top_of_segment[segment], shadow_descent});
      nearest_of_segment[segment] = kNoBin;
      top_of_segment[segment] = 0.0f;
      descent_of_segment[segment] = kNoShadow;
    }
  }

  // The shadows, grouped by segment (a counting sort).
  for (const Span& span : spans) {
    for (const SegmentNearest& entry : span.segment_nearest) {
      if (entry.shadow_descent != kNoShadow) ++scan.shadow_begin_[entry.segment + 1];
    }
  }
  for (int segment = 0; segment < num_segments; ++segment) {
    scan.shadow_begin_[segment + 1] += scan.shadow_begin_[segment];
  }
  scan.shadows_.resize(scan.shadow_begin_[num_segments]);
  {
    std::vector<int> next(scan.shadow_begin_.begin(), scan.shadow_begin_.end() - 1);
    for (const Span& span : spans) {
      for (const SegmentNearest& entry : span.segment_nearest) {
        if (entry.shadow_descent == kNoShadow) continue;
        scan.shadows_[next[entry.segment]++] = Shadow{entry.nearest_bin, entry.shadow_descent};
      }
    }
  }

  if (options.type == VirtualScanType::kOriginal) {
    for (int segment = 0; segment < num_segments; ++segment) {
      const float nearest = scan.nearest_range_m_[segment];
      const int hit = std::isfinite(nearest) ? static_cast<int>(nearest * bins_per_m) : num_bins;
      for (int bin = 0; bin < num_bins; ++bin) {
        const size_t index = scan.Index(segment, bin);
        scan.states_[index] = bin < hit ? BinState::kFree : (bin == hit ? BinState::kOccupied : BinState::kOccluded);
      }
      if (hit < num_bins) {
        const int object = nearest_object_of_segment[segment];
        scan.object_of_bin_[scan.Index(segment, hit)] = object;
        const std::vector<SegmentNearest>& covered = spans[object].segment_nearest;  // Sorted by segment.
        const auto entry = std::lower_bound(covered.begin(), covered.end(), segment,
                                            [](const SegmentNearest& e, int s) { return e.segment < s; });
        const float top_height_m = entry != covered.end() && entry->segment == segment ? entry->top_height_m : 0.0f;
        for (int bin = spans[object].bmin; bin <= spans[object].bmax; ++bin) {
          scan.marked_bins_.push_back(MarkedBin{segment, bin, top_height_m});
        }
      }
    }
    return scan;
  }

  // Improved scan: objects mark their spans over the free background.
  // Per object: free before b_j, occupied at b_j, occluded up to b_max.
  for (size_t o = 0; o < objects.size(); ++o) {
    const Span& span = spans[o];
    for (const auto& [segment, nearest_bin, top_height_m, shadow_descent] : span.segment_nearest) {
      for (int bin = span.bmin; bin <= span.bmax; ++bin) {
        const BinState state =
            bin < nearest_bin ? BinState::kFree : (bin == nearest_bin ? BinState::kOccupied : BinState::kOccluded);
        scan.Mark(segment, bin, state, static_cast<int32_t>(o));
        scan.marked_bins_.push_back(MarkedBin{segment, bin, top_height_m});
      }
    }
  }
  return scan;
}

}  // namespace rackscan::vehicle_detection
