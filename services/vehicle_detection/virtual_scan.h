#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_H_

// The 2D virtual scan: a polar grid around the vehicle origin of `num_segments` angular segments (segment 0
// starts at azimuth -pi) x `num_bins` range bins of `bin_size_m` (paper: 720 x 400 x 0.2 m).
//
// kImproved (Chen et al., Sec. III-A): objects are the processing unit. For object o_i with nearest and
// furthest bins b_min, b_max (over all its points) and each segment j it covers, b_j is the nearest bin its
// points occupy; bins [b_min, b_j) are free, b_j is occupied and (b_j, b_max] are occluded. Where marks of
// several objects meet, occupied beats occluded beats free. Every bin that no object marks is free, as in
// the paper's Fig. 2b: a 3D lidar sees over low objects, so only objects' own spans carry occlusion. A vehicle
// behind a lower object in the same segment keeps its occupied bins.
//
// Both kinds also keep how far the lidar saw at vehicle height: per segment the farthest ground or obstacle
// return no higher than `observation_height_m` above the ground, beyond which nothing was observed (hidden
// behind a tall object, or out of reach). Scan differencing needs "observed free", not merely "nothing
// marked", before it calls an occupied bin new.
//
// kOriginal (Petrovskaya & Thrun): per segment only the range to the nearest obstacle point is kept; bins
// before it are free, its bin is occupied and all bins behind are occluded; a segment without returns is
// free. A vehicle behind a lower object is lost.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/point_cloud.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/object_clustering.h"
#include "services/vehicle_detection/options.h"

namespace rackscan::vehicle_detection {

// Numeric order is the merge priority of the improved scan.
enum class BinState : uint8_t {
  kUnknown = 0,
  kFree = 1,
  kOccluded = 2,
  kOccupied = 3,
};

// One bin marked by an object's span; the sparse set the differencing looks at.
struct MarkedBin {
  int32_t segment;
  int32_t bin;
  // Height above the ground of the marking object's highest return in this segment, metres.
  float top_height_m = 0.0f;
};

class VirtualScan {
 public:
  // Builds the scan of one merged lidar scan in the vehicle frame. `ground` carries the per-point range and
  // azimuth; `objects` the clustered obstacle points. INVALID_ARGUMENT when the options are malformed.
  // `lidar_height_m` (> 0) lets obstacle returns bound the floor range too (floor_range_m); 0 leaves it to the
  // ground returns. `recycled`, when given, is a scan that is no longer needed: its buffers (1.4 MB at
  // 720 x 400) are reused instead of allocated and page-faulted anew, and it is left empty. The result does not
  // depend on it.
  static absl::StatusOr<VirtualScan> Build(const PointCloud& cloud, const GroundSegmentation& ground,
                                           const std::vector<ClusteredObject>& objects,
                                           const VirtualScanOptions& options, double lidar_height_m = 0.0,
                                           VirtualScan* recycled = nullptr);

  VirtualScanType type() const { return options_.type; }
  int num_segments() const { return options_.num_segments; }
  int num_bins() const { return options_.num_bins; }
  double bin_size_m() const { return options_.bin_size_m; }

  BinState state(int segment, int bin) const { return states_[Index(segment, bin)]; }
  // The object (index into the objects given to Build) occupying the bin, or -1.
  int32_t object_at(int segment, int bin) const { return object_of_bin_[Index(segment, bin)]; }
  // Metric range to the nearest obstacle point of the segment, or +infinity when it has none.
  float nearest_range_m(int segment) const { return nearest_range_m_[segment]; }
  // One past the farthest bin of the segment that a return at vehicle height lies in (0: none observed).
  int observed_bins(int segment) const { return observed_bins_[segment]; }
  // Range of the segment's nearest ground return, where the lidar's lowest beam first reaches the floor;
  // segments without one (blocked near by) take the smallest over all segments, +infinity when no segment
  // has one. Nearer than it the lidar sees only what stands high enough (see scan_differencing.h). Built with
  // a lidar height H, an obstacle return at range r and height h < H bounds it too, by r H / (H - h): the
  // beam that hit it passed that low there, so the lowest beam, modelled as the line from H at the vehicle
  // origin to the floor, reaches the floor no farther. Without that bound an object standing where the lowest
  // beam meets the floor hides the floor there, the nearest ground return is the far end of its shadow, and
  // the modelled beam passes metres too high over the object.
  float floor_range_m(int segment) const { return floor_range_m_[segment]; }
  // The shadows of the segment's objects (built with a lidar height H > 0; none without one): per object
  // covering the segment with returns below H only there, its nearest bin and the smallest descent of a beam
  // from H at the vehicle origin to one of those returns. Objects are taken as solid below their returns, so
  // a beam that descended faster hit the object, and behind it the lowest beam that can have passed is at
  // H - descent x range: there the lidar saw only what stands higher (a low pallet stack hides the floor and
  // the lower stacks behind it, although the improved scan marks those bins free). An object reaching H in the
  // segment (a rack, a wall, a forklift's mast) casts none there: racks are open below their beams, and behind
  // a wall nothing was observed anyway (observed_bins). In no particular order within a segment.
  struct Shadow {
    int32_t nearest_bin;
    float descent;  // (H - h) / r of the object's return that descends least, metres per metre
  };
  const Shadow* shadows_begin(int segment) const { return shadows_.data() + shadow_begin_[segment]; }
  const Shadow* shadows_end(int segment) const { return shadows_.data() + shadow_begin_[segment + 1]; }
  // The bins that objects' spans marked (improved) or the nearest object's span (original).
  const std::vector<MarkedBin>& marked_bins() const { return marked_bins_; }

  // Segment and bin of a vehicle-frame point; false when it lies beyond the last bin.
  bool Locate(const Eigen::Vector2d& point_vehicle_m, int* segment, int* bin) const;
  // State at a vehicle-frame point; kUnknown beyond the last bin.
  BinState StateAt(const Eigen::Vector2d& point_vehicle_m) const;
  // Centre of a bin in the vehicle frame.
  Eigen::Vector2d BinCenter(int segment, int bin) const;
  // Centre azimuth of a segment, radians in (-pi, pi).
  double SegmentAzimuthRad(int segment) const;
  // Segment of an azimuth in radians (any value; wrapped).
  int SegmentOf(double azimuth_rad) const;

  // Counts of bins per state (for tests and statistics).
  int CountBins(BinState state) const;

 private:
  // Every bin starts in `initial_state`, with no object; buffers are taken from `recycled` when given.
  VirtualScan(const VirtualScanOptions& options, BinState initial_state, VirtualScan* recycled);
  size_t Index(int segment, int bin) const { return static_cast<size_t>(segment) * options_.num_bins + bin; }
  void Mark(int segment, int bin, BinState state, int32_t object);

  VirtualScanOptions options_;
  std::vector<BinState> states_;
  std::vector<int32_t> object_of_bin_;
  std::vector<float> nearest_range_m_;
  std::vector<int> observed_bins_;
  std::vector<float> floor_range_m_;
  std::vector<MarkedBin> marked_bins_;
  // The shadows grouped by segment: segment s owns [shadow_begin_[s], shadow_begin_[s + 1]).
  std::vector<Shadow> shadows_;
  std::vector<int> shadow_begin_;
  double segments_per_rad_ = 0.0;
  // Unit vector of each segment's centre azimuth (the cos and sin of SegmentAzimuthRad).
  std::vector<Eigen::Vector2d> segment_directions_;
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_H_
