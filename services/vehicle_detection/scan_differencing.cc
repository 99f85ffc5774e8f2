#include "services/vehicle_detection/scan_differencing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace rackscan::vehicle_detection {
namespace {

// True when `scan` has an occupied bin within the tolerance window around (segment, bin).
bool OccupiedNearby(const VirtualScan& scan, int segment, int bin, const DifferencingOptions& options) {
  const int num_segments = scan.num_segments();
  for (int ds = -options.tolerance_segments; ds <= options.tolerance_segments; ++ds) {
    const int s = ((segment + ds) % num_segments + num_segments) % num_segments;
    for (int db = -options.tolerance_bins; db <= options.tolerance_bins; ++db) {
      const int b = bin + db;
      if (b < 0 || b >= scan.num_bins()) continue;
      if (scan.state(s, b) == BinState::kOccupied) return true;
    }
  }
  return false;
}

// Observed free: see scan_differencing.h.
bool ObservedFreeBin(const VirtualScan& scan, int segment, int bin, const DifferencingOptions& options) {
  const BinState state = scan.state(segment, bin);
  if (state == BinState::kUnknown || state == BinState::kOccupied) return false;
  if (state == BinState::kFree && bin >= scan.observed_bins(segment)) return false;
  return !OccupiedNearby(scan, segment, bin, options);
}

// The near blind-zone test asks the object's top to clear the beam by this much, metres: the linear beam
// model, the segment's floor range and the bin grid are each a few centimetres off at the zone's edge.
constexpr double kBlindZoneHeightMarginM = 0.1;

// True when the lowest beam of `scan` that reached the bin passed below `top_height_m` there, so an object
// that tall standing there would have been seen. Beams descend linearly from the lidar's height at the vehicle
// origin; the lowest reaches the floor at the segment's floor range (the near blind zone), and `with_shadows`
// none that reached the bin descended faster than one passing over the objects nearer in the segment
// (VirtualScan::Shadow).
bool SeenAtHeight(const VirtualScan& scan, int segment, int bin, float top_height_m, bool with_shadows,
                  const DifferencingOptions& options) {
  if (!(options.lidar_height_m > 0.0)) return true;
  // The nearest range the tolerance allows: the bin is "seen" only if the beam was low enough there too.
  const int near_bin = std::max(0, bin - options.tolerance_bins);
  const double range_m = near_bin * scan.bin_size_m();
  const double floor_range_m = scan.floor_range_m(segment);
  // The steepest descent of a beam that reached the bin, metres per metre of range.
  double descent = std::isfinite(floor_range_m) && floor_range_m > 0.0 ? options.lidar_height_m / floor_range_m
                                                                       : std::numeric_limits<double>::infinity();
  if (with_shadows) {
    for (const VirtualScan::Shadow* shadow = scan.shadows_begin(segment); shadow != scan.shadows_end(segment);
         ++shadow) {
      if (shadow->nearest_bin < near_bin) descent = std::min(descent, static_cast<double>(shadow->descent));
    }
  }
  if (!std::isfinite(descent)) return true;
  const double lowest_beam_m = options.lidar_height_m - descent * range_m;
  if (lowest_beam_m <= 0.0) return true;
  return top_height_m >= lowest_beam_m + kBlindZoneHeightMarginM;
}

// Compares the marked bins of `from` against `to`. `forward` is true for current-against-previous.
void CompareMarked(const VirtualScan& from, const Pose2& map_from_from, const VirtualScan& to,
                   const Pose2& to_from_map, bool forward, const DifferencingOptions& options,
                   ScanDifference* difference) {
  const Pose2 to_from_from = to_from_map.Compose(map_from_from);
  std::vector<uint8_t> seen(static_cast<size_t>(from.num_segments()) * from.num_bins(), 0);
  for (const MarkedBin& marked : from.marked_bins()) {
    const size_t key = static_cast<size_t>(marked.segment) * from.num_bins() + marked.bin;
    if (seen[key]) continue;
    seen[key] = 1;
    const BinState here = from.state(marked.segment, marked.bin);
    if (here == BinState::kUnknown) continue;
    const Eigen::Vector2d center = from.BinCenter(marked.segment, marked.bin);
    int segment = 0;
    int bin = 0;
    if (!to.Locate(to_from_from.Apply(center), &segment, &bin)) continue;
    const BinState there = to.state(segment, bin);
    const int32_t object = from.object_at(marked.segment, marked.bin);
    ChangedBin change{ChangeType::kNew, map_from_from.Apply(center), marked.segment, marked.bin, object};
    const bool observed_free_there = ObservedFreeBin(to, segment, bin, options);
    if (forward) {
      if (here == BinState::kOccupied) {
        if (object >= 0) ++difference->occupied_bins_per_object[object];
        if (observed_free_there &&
            SeenAtHeight(to, segment, bin, marked.top_height_m, options.shadow_test, options)) {
          change.type = ChangeType::kNew;
          if (object >= 0) ++difference->new_bins_per_object[object];
          difference->changes.push_back(change);
        }
      } else if (here == BinState::kOccluded && there == BinState::kFree) {
        change.type = ChangeType::kNewlyOccluded;
        difference->changes.push_back(change);
      }
    } else {
      // `from` is the previous scan, `to` the current one.
      if (here == BinState::kOccupied && observed_free_there) {
        change.type = ChangeType::kVanished;
        difference->changes.push_back(change);
      } else if (here == BinState::kOccluded && there == BinState::kFree) {
        change.type = ChangeType::kNewlyFree;
        change.object = -1;
        difference->changes.push_back(change);
      }
    }
  }
}

}  // namespace

bool IsObservedFree(const VirtualScan& scan, const Eigen::Vector2d& point_vehicle_m,
                    const DifferencingOptions& options) {
  int segment = 0;
  int bin = 0;
  if (!scan.Locate(point_vehicle_m, &segment, &bin)) return false;
  return ObservedFreeBin(scan, segment, bin, options);
}

bool IsObservedFreeAtHeight(const VirtualScan& scan, const Eigen::Vector2d& point_vehicle_m, double height_m,
                            const DifferencingOptions& options) {
  int segment = 0;
  int bin = 0;
  if (!scan.Locate(point_vehicle_m, &segment, &bin)) return false;
  return ObservedFreeBin(scan, segment, bin, options) &&
         SeenAtHeight(scan, segment, bin, static_cast<float>(height_m), /*with_shadows=*/true, options);
}

int ScanDifference::CountOf(ChangeType type) const {
  return static_cast<int>(
      std::count_if(changes.begin(), changes.end(), [type](const ChangedBin& c) { return c.type == type; }));
}

absl::StatusOr<ScanDifference> DifferenceScans(const VirtualScan& previous, const Pose2& map_from_previous,
                                               const VirtualScan& current, const Pose2& map_from_current,
                                               int num_current_objects, const DifferencingOptions& options) {
  if (previous.num_segments() != current.num_segments() || previous.num_bins() != current.num_bins() ||
      previous.bin_size_m() != current.bin_size_m() || previous.type() != current.type()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "virtual scans differ in geometry or type: ", previous.num_segments(), "x", previous.num_bins(), " vs ",
        current.num_segments(), "x", current.num_bins()));
  }
  if (num_current_objects < 0) return absl::InvalidArgumentError("num_current_objects must be >= 0");
  ScanDifference difference;
  difference.new_bins_per_object.assign(num_current_objects, 0);
  difference.occupied_bins_per_object.assign(num_current_objects, 0);
  CompareMarked(current, map_from_current, previous, map_from_previous.Inverse(), /*forward=*/true, options,
                &difference);
  CompareMarked(previous, map_from_previous, current, map_from_current.Inverse(), /*forward=*/false, options,
                &difference);
  for (int o = 0; o < num_current_objects; ++o) {
    const int fresh = difference.new_bins_per_object[o];
    const int occupied = difference.occupied_bins_per_object[o];
    if (fresh >= options.min_new_bins && occupied > 0 &&
        static_cast<double>(fresh) >= options.min_new_fraction * occupied) {
      difference.dynamic_candidates.push_back(o);
    }
  }
  return difference;
}

}  // namespace rackscan::vehicle_detection
