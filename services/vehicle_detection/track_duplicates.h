#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_TRACK_DUPLICATES_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_TRACK_DUPLICATES_H_

// One track per vehicle: which tracks lie on a vehicle an older track already holds.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"

namespace rackscan::vehicle_detection {

// True when `point` lies in the rectangle of half sizes (hx, hy) centred and turned as `pose`.
bool InsideRectangle(const Pose2& pose, double hx, double hy, const Eigen::Vector2d& point);

struct TrackFootprint {
  Pose2 pose_map;                                    // rectangle centre and yaw
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  bool confirmed = false;
};

// Two confirmed tracks closer than half the model's length whose velocities differ by less than this are one
// vehicle, m/s.
constexpr double kSameMotionVelocityMps = 0.3;

// For tracks ordered oldest first: true for each track that duplicates an older track kept before it, which
// is when its centre lies inside the older one's length_m x width_m rectangle, or when both are confirmed,
// their centres are less than length_m / 2 apart and their velocities differ by less than
// kSameMotionVelocityMps (two fits on two parts of one vehicle, e.g. a tugger's cab and its load, that the
// first test misses because they lie side by side). A duplicate is compared with no later track.
std::vector<bool> FindDuplicateTracks(const std::vector<TrackFootprint>& oldest_first, double length_m,
                                      double width_m);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_TRACK_DUPLICATES_H_
