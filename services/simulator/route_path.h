#ifndef RACKSCAN_SERVICES_SIMULATOR_ROUTE_PATH_H_
#define RACKSCAN_SERVICES_SIMULATOR_ROUTE_PATH_H_

// A smooth planar path through waypoints, parametrised by arc length. Every corner of the waypoint polyline
// is replaced by a circular fillet tangent to both segments, so vehicles following it turn on arcs of a
// known radius (the AGV cannot turn tighter than about 2.04 m, see common/kinematics/bicycle_model.h).

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/geometry.h"

namespace rackscan::sim {

class RoutePath {
 public:
  // waypoints in the world frame (metres), at least 2 and no two consecutive equal; `closed` joins the last
  // to the first. corner_radius_m >= 0 is the fillet radius, reduced at a corner where the neighbouring
  // segments are too short to hold it (each fillet uses at most half of each segment). INVALID_ARGUMENT
  // for fewer than 2 waypoints, coincident or non-finite waypoints, or a negative radius.
  static absl::StatusOr<RoutePath> Create(const std::vector<Eigen::Vector2d>& waypoints, bool closed,
                                          double corner_radius_m = 0.0);

  double length_m() const { return cumulative_m_.back(); }
  bool closed() const { return closed_; }

  // The point, heading (rad) and pose at arc length s (metres). s is wrapped for a closed path and clamped
  // to [0, length] for an open one.
  Eigen::Vector2d PointAt(double s_m) const;
  double HeadingAt(double s_m) const;
  Pose2 PoseAt(double s_m) const;
  // The arc length of the path point nearest to `point`; search_from_m / search_window_m restrict the search
  // to [from - window, from + window] (a full search when window <= 0).
  double NearestArcLength(const Eigen::Vector2d& point, double search_from_m, double search_window_m) const;

  const std::vector<Eigen::Vector2d>& points() const { return points_; }

 private:
  RoutePath() = default;
  double Wrap(double s_m) const;
  size_t SegmentAt(double s_m) const;

  bool closed_ = false;
  std::vector<Eigen::Vector2d> points_;  // dense polyline; for a closed path the first point is repeated last
  std::vector<double> cumulative_m_;     // arc length at each point
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_ROUTE_PATH_H_
