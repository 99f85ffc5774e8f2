#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_

// Scan differencing (Petrovskaya & Thrun; Chen et al. Fig. 3) between two consecutive virtual scans, with the
// ego-motion compensated by the two map_from_vehicle poses: the centre of each bin of one scan is carried
// through the map frame into the other scan's polar grid and the two states are compared.
//   kNew:            occupied now, not occupied (free or occluded) before (red in Fig. 3).
//   kVanished:       occupied before, not occupied now (green).
//   kNewlyFree:      occluded before, free now (yellow).
//   kNewlyOccluded:  free before, occluded now (cyan).
// Only bins that an object's span marked in either scan are compared (VirtualScan::marked_bins()); these
// hold every occupied and occluded bin of the improved scan, so no change of those kinds is missed, while
// the cost stays proportional to the objects, not to the 288 000 bins. A "new" or "vanished" bin needs the
// other scan to have no occupied bin within (tolerance_segments, tolerance_bins) of it, which absorbs the
// aliasing between two polar grids that moved against each other. "Not occupied" includes occluded: in the
// paper's improved scan an object's span marks everything behind its nearest bins up to its furthest bin
// as occluded, so a vehicle moving behind a long low object moves through occluded, not free, bins.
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

// True when the vehicle-frame point lies in a bin of `scan` that is free or occluded, with no occupied bin
// within the tolerance window (false beyond the last bin).
bool IsUnoccupiedWithMargin(const VirtualScan& scan, const Eigen::Vector2d& point_vehicle_m,
                            const DifferencingOptions& options);

// Compares `current` (taken at map_from_current) against `previous` (taken at map_from_previous).
// `num_current_objects` sizes the per-object counters. INVALID_ARGUMENT when the two scans differ in
// geometry. Thread-compatible.
absl::StatusOr<ScanDifference> DifferenceScans(const VirtualScan& previous, const Pose2& map_from_previous,
                                               const VirtualScan& current, const Pose2& map_from_current,
                                               int num_current_objects, const DifferencingOptions& options);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_SCAN_DIFFERENCING_H_
