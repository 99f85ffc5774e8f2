#include "services/inventory_mapping/map/rack_face_coverage.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"

namespace rackscan::mapping {
namespace {

// The footprint's point in its own frame (x along the yaw, y across), floor plane.
Eigen::Vector2d ToFootprint(const Cuboid& rack, const Eigen::Vector2d& world) {
  const Eigen::Vector2d d = world - rack.center_m.head<2>();
  const double c = std::cos(rack.yaw_rad);
  const double s = std::sin(rack.yaw_rad);
  return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}

bool InsideFootprint(const Cuboid& rack, const Eigen::Vector2d& world) {
  const Eigen::Vector2d local = ToFootprint(rack, world);
  return std::abs(local.x()) <= 0.5 * rack.size_m.x() && std::abs(local.y()) <= 0.5 * rack.size_m.y();
}

bool SegmentCrossesFootprint(const Cuboid& rack, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d p = ToFootprint(rack, a);
  double t_enter = 0.0;
  double t_exit = 0.0;
  return IntersectRayWithBox<2>(p, ToFootprint(rack, b) - p, 0.5 * rack.size_m.head<2>(), &t_enter, &t_exit) &&
         t_enter <= 1.0;
}

}  // namespace

absl::StatusOr<RackFaceCoverage> RackFaceCoverage::Create(const std::vector<Cuboid>& rack_footprints,
                                                          const FaceCoverageOptions& options) {
  if (!(options.segment_length_m >= 0.05 && options.segment_length_m <= 10.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("segment_length_m = ", options.segment_length_m, " must lie in [0.05, 10]"));
  }
  if (!(options.max_range_m > 0.0 && options.max_range_m <= 100.0)) {
    return absl::InvalidArgumentError(absl::StrCat("max_range_m = ", options.max_range_m, " must lie in (0, 100]"));
  }
  if (!(options.min_incidence_cos >= 0.0 && options.min_incidence_cos <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_incidence_cos = ", options.min_incidence_cos, " must lie in [0, 1]"));
  }
  if (!(options.closed_side_probe_m >= 0.0 && options.closed_side_probe_m <= 5.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("closed_side_probe_m = ", options.closed_side_probe_m, " must lie in [0, 5]"));
  }
  for (size_t i = 0; i < rack_footprints.size(); ++i) {
    const Cuboid& rack = rack_footprints[i];
    if (!rack.center_m.allFinite() || !std::isfinite(rack.yaw_rad) || !rack.size_m.allFinite() ||
        (rack.size_m.array() <= 0.0).any()) {
      return absl::InvalidArgumentError(
          absl::StrCat("rack ", i, " has a non-finite pose or a non-positive size; check the layout"));
    }
  }
  return RackFaceCoverage(rack_footprints, options);
}

RackFaceCoverage::RackFaceCoverage(std::vector<Cuboid> racks, const FaceCoverageOptions& options)
    : options_(options), racks_(std::move(racks)) {
  for (size_t r = 0; r < racks_.size(); ++r) {
    const Cuboid& rack = racks_[r];
    // The long axis of the footprint in the world frame; the faces are the two sides along it.
    const bool x_is_long = rack.size_m.x() >= rack.size_m.y();
    const double along_yaw = rack.yaw_rad + (x_is_long ? 0.0 : 0.5 * M_PI);
    const double length = x_is_long ? rack.size_m.x() : rack.size_m.y();
    const double depth = x_is_long ? rack.size_m.y() : rack.size_m.x();
    const Eigen::Vector2d along(std::cos(along_yaw), std::sin(along_yaw));
    const Eigen::Vector2d across(-along.y(), along.x());
    const int count = std::max(1, static_cast<int>(std::round(length / options_.segment_length_m)));
    for (const double side : {1.0, -1.0}) {
      const Eigen::Vector2d normal = side * across;
      const Eigen::Vector2d face_center = rack.center_m.head<2>() + normal * (0.5 * depth);
      const Eigen::Vector2d probe = face_center + normal * options_.closed_side_probe_m;
      bool closed = false;
      for (size_t other = 0; other < racks_.size() && !closed; ++other) {
        closed = other != r && InsideFootprint(racks_[other], probe);
      }
      if (closed) continue;
      for (int k = 0; k < count; ++k) {
        const double offset = (k + 0.5) * length / count - 0.5 * length;
        const Eigen::Vector2d point = face_center + along * offset;
        segments_.push_back(FaceSegment{Eigen::Vector3d(point.x(), point.y(), rack.center_m.z()), normal,
                                        static_cast<int>(r)});
      }
    }
  }
  seen_.assign(segments_.size(), false);
}

bool RackFaceCoverage::LineOfSight(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int own_rack) const {
  for (size_t r = 0; r < racks_.size(); ++r) {
    if (static_cast<int>(r) != own_rack && SegmentCrossesFootprint(racks_[r], a, b)) return false;
  }
  return true;
}

int RackFaceCoverage::Observe(const Rigid3& world_from_camera, const depth::PinholeIntrinsics& intrinsics) {
  const Rigid3 camera_from_world = world_from_camera.inverse();
  const Eigen::Vector2d camera_xy = world_from_camera.translation().head<2>();
  int fresh = 0;
  for (size_t i = 0; i < segments_.size(); ++i) {
    if (seen_[i]) continue;
    const FaceSegment& segment = segments_[i];
    const Eigen::Vector3d in_camera = camera_from_world * segment.center_m;
    if (in_camera.z() <= 0.0 || in_camera.norm() > options_.max_range_m) continue;
    const double u = intrinsics.fx_px * in_camera.x() / in_camera.z() + intrinsics.cx_px;
    const double v = intrinsics.fy_px * in_camera.y() / in_camera.z() + intrinsics.cy_px;
    if (u < -0.5 || v < -0.5 || u > intrinsics.width_px - 0.5 || v > intrinsics.height_px - 0.5) continue;
    const Eigen::Vector2d to_camera = camera_xy - segment.center_m.head<2>();
    const double distance_xy = to_camera.norm();
    if (distance_xy < 1e-9 || segment.normal.dot(to_camera) < options_.min_incidence_cos * distance_xy) continue;
    if (!LineOfSight(camera_xy, segment.center_m.head<2>(), segment.rack)) continue;
    seen_[i] = true;
    ++seen_count_;
    ++fresh;
  }
  return fresh;
}

double RackFaceCoverage::coverage() const {
  return segments_.empty() ? 0.0 : static_cast<double>(seen_count_) / static_cast<double>(segments_.size());
}

}  // namespace rackscan::mapping
