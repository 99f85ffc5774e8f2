#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_

// Scan differencing (Petrovskaya & Thrun; Chen et al. Fig. 3) between two consecutive virtual scans, with the
// ego-motion compensated by the two map_from_vehicle poses: the centre of each bin of one scan is carried
// through the map frame into the other scan's polar grid and the two states are compared.
//   kNew:            occupied now, observed free before (red in Fig. 3).
//   kVanished:       occupied before, observed free now (green).
//   kNewlyFree:      occluded before, free now (yellow).
//   kNewlyOccluded:  free before, occluded now (cyan).
// Only bins that an object's span marked in either scan are compared (VirtualScan::marked_bins()); these
// hold every occupied and occluded bin of the improved scan, so no change of those kinds is missed, while
// the cost stays proportional to the objects, not to the 288 000 bins.
// "Observed free" (IsObservedFree) is the motion evidence of Petrovskaya & Thrun: no occupied bin lies
// within (tolerance_segments, tolerance_bins) of the bin, which absorbs the aliasing between two polar grids
// that moved against each other, and the bin is either occluded by an object's span or free and within the
// range the lidar saw at vehicle height in its segment (VirtualScan::observed_bins). Occluded counts: in the
// improved scan the lidar saw over the lower object that marked it, so a vehicle moving behind a long low
// object, or a vehicle's near face moving into the span it had, still makes new bins (kept for the original
// scan too, as before, so the comparison of the two scans differs in the scan alone). A free bin beyond the
// observed range was never seen: a surface that only comes into view there (a far rack through a gap in the
// near one, the rest of a face as the AGV passes a rack's end) is not new.
// The near blind zone (with options.lidar_height_m > 0, an addition to the paper): a roof lidar's lowest beam
// reaches the floor only some metres out (4.9 m for the AGV's at 2.05 m and -22.5 degrees), and nearer it
// sees only what stands higher than the beam there. A bin is new only when the previous scan's beam passed
// below the top of the object now occupying it; otherwise the top of a low pallet, whose visible part
// grows at the AGV's speed as the AGV drives away from it, would look like a vehicle following the AGV.
// The beam is taken to descend linearly from lidar_height_m at the vehicle origin to the floor at the
// segment's floor range (VirtualScan::floor_range_m: the nearest ground return, or nearer where an obstacle
// return low on the beam shows it reached the floor sooner), which errs towards "seen" for a lidar ahead of
// the origin.
// Shadows (with options.shadow_test as well, an addition to the paper): a bin is new only when the previous
// scan's beams also reached it low enough past the objects nearer in its segment (VirtualScan::Shadow: each
// object below the lidar hides what stands lower than the line from the lidar over its top). The improved
// scan marks the bins behind a low object free, so otherwise a lower pallet stack behind it, coming into view
// as the AGV moves aside, would look as if it had just arrived there.
// A current object is a dynamic candidate when at least `min_new_bins` of its occupied bins are new and they
// are at least `min_new_fraction` of them.

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/virtual_scan.h"

namespace rackscan::vehicle_detection {

enum class ChangeType : uint8_t {
  kNew = 0,
  kVanished = 1,
  kNewlyFree = 2,
  kNewlyOccluded = 3,
};

struct ChangedBin {
  ChangeType type;
  Eigen::Vector2d map_xy_m;  // Bin centre in the map frame (of the scan the bin belongs to).
  int32_t segment;           // Bin of the current scan (kNew, kNewlyOccluded) or the previous (others).
  int32_t bin;
  int32_t object;            // Current object for kNew / kNewlyOccluded, previous object for kVanished, or -1.
};

struct ScanDifference {
  std::vector<ChangedBin> changes;
  std::vector<int> new_bins_per_object;       // Indexed by current object.
  std::vector<int> occupied_bins_per_object;  // Indexed by current object.
  std::vector<int> dynamic_candidates;        // Current object indices, ascending.
  int CountOf(ChangeType type) const;
};

// True when the vehicle-frame point lies in a bin of `scan` that is observed free (above); false beyond the
// last bin.
bool IsObservedFree(const VirtualScan& scan, const Eigen::Vector2d& point_vehicle_m,
                    const DifferencingOptions& options);

// True when the vehicle-frame point is observed free (IsObservedFree) and, with options.lidar_height_m > 0, the
// lowest beam that reached it passed below `height_m` (the near blind zone and the shadows above, the shadows
// whatever options.shadow_test says): an object that tall standing at the point would have been seen.
bool IsObservedFreeAtHeight(const VirtualScan& scan, const Eigen::Vector2d& point_vehicle_m, double height_m,
                            const DifferencingOptions& options);

// Compares `current` (taken at map_from_current) against `previous` (taken at map_from_previous).
// `num_current_objects` sizes the per-object counters. INVALID_ARGUMENT when the two scans differ in
// geometry. Thread-compatible.
absl::StatusOr<ScanDifference> DifferenceScans(const VirtualScan& previous, const Pose2& map_from_previous,
                                               const VirtualScan& current, const Pose2& map_from_current,
                                               int num_current_objects, const DifferencingOptions& options);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_
