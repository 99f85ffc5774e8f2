#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_RACK_FACE_COVERAGE_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_RACK_FACE_COVERAGE_H_

// How much of the warehouse's rack faces a counting session has looked at: the runtime form of the
// exploration coverage (services/navigation/explore/training_env.h). The two long sides of each rack
// footprint are cut into segments; a segment is seen once a camera frame has its centre (at the rack's mid
// height) inside the image, in front of the camera within max_range_m, on a face turned towards the camera
// (cosine of the incidence at least min_incidence_cos), with no other rack footprint on the line of sight
// in the floor plane. A side that another rack closes off (back-to-back rows) has no segments: no camera
// can see it. Only the layout's racks occlude; pallets, vehicles and people do not.
//
// Units: metres and radians, world frame (z up). Thread-compatible.

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/inventory_mapping/depth/pinhole_intrinsics.h"

namespace rackscan::mapping {

struct FaceCoverageOptions {
  double segment_length_m = 0.5;  // the coverage unit along a face
  // Farther than this a face is not counted as seen (the map creator's high position preset counts boxes
  // up to 5 m away, map_creator_options.h).
  double max_range_m = 5.0;
  double min_incidence_cos = 0.25;  // faces seen at grazing angles beyond this do not count
  // A side whose outward neighbourhood this deep lies inside another rack is closed off.
  double closed_side_probe_m = 0.3;
};

struct FaceSegment {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  // on the face, at the rack's mid height
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();    // unit, out of the rack, floor plane
  int rack = 0;                                        // index into the racks given to Create
};

class RackFaceCoverage {
 public:
  // INVALID_ARGUMENT for options out of range or a rack with a non-finite or non-positive size. No racks
  // gives an empty coverage (coverage() is 0).
  static absl::StatusOr<RackFaceCoverage> Create(const std::vector<Cuboid>& rack_footprints,
                                                 const FaceCoverageOptions& options);

  // Marks the segments this camera frame sees; returns how many were new. world_from_camera in OpenCV's
  // camera convention (x right, y down, z forward).
  int Observe(const Rigid3& world_from_camera, const depth::PinholeIntrinsics& intrinsics);

  // Share of segments seen so far, in [0, 1]; 0 without segments.
  double coverage() const;
  int segments() const { return static_cast<int>(segments_.size()); }
  int seen() const { return seen_count_; }
  const std::vector<FaceSegment>& face_segments() const { return segments_; }

 private:
  RackFaceCoverage(std::vector<Cuboid> racks, const FaceCoverageOptions& options);
  // True when no rack footprint other than `own_rack` crosses the floor-plane segment a-b.
  bool LineOfSight(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int own_rack) const;

  FaceCoverageOptions options_;
  std::vector<Cuboid> racks_;
  std::vector<FaceSegment> segments_;
  std::vector<bool> seen_;
  int seen_count_ = 0;
};

}  // namespace rackscan::mapping

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_RACK_FACE_COVERAGE_H_
