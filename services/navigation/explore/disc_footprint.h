#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_DISC_FOOTPRINT_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_DISC_FOOTPRINT_H_

// The vehicle footprint of the 2D exploration code: discs of one radius centred on the x axis of base_link,
// from the rear to the front, spaced at most one radius apart (so the union covers the body without gaps wider
// than a disc). The training environment's collision test, the frontier policy's rollouts and the action
// shield all measure margins with it, so that they agree on what a collision is.

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "common/geometry.h"

namespace rackscan::navigation {

struct DiscFootprint {
  double rear_x_m = -0.2;  // centre of the rearmost disc, base_link x
  double front_x_m = 1.2;  // centre of the foremost disc
  double radius_m = 0.55;
};

// True when the radius is positive and the front is not behind the rear.
inline bool IsValidFootprint(const DiscFootprint& footprint) {
  return footprint.radius_m > 0.0 && footprint.front_x_m >= footprint.rear_x_m && std::isfinite(footprint.rear_x_m) &&
         std::isfinite(footprint.front_x_m);
}

// The smallest margin of the footprint's discs at `pose` (world_from_vehicle): clearance minus radius, metres;
// negative in collision. `clearance_m(world_point)` is the distance from a point to the nearest obstacle's
// surface (+inf where nothing is known).
template <typename ClearanceFn>
double FootprintMargin(const DiscFootprint& footprint, const Pose2& pose, const ClearanceFn& clearance_m) {
  const double span = footprint.front_x_m - footprint.rear_x_m;
  const int discs = std::max(2, static_cast<int>(std::ceil(span / footprint.radius_m)) + 1);
  double margin = std::numeric_limits<double>::infinity();
  for (int i = 0; i < discs; ++i) {
    const double x = footprint.rear_x_m + span * i / (discs - 1);
    margin = std::min(margin, clearance_m(pose.Apply(Eigen::Vector2d(x, 0.0))) - footprint.radius_m);
  }
  return margin;
}

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_DISC_FOOTPRINT_H_
