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
  int support_points = 0;  // points on the rectangle in the last fit
};

// Two confirmed tracks whose rectangles would overlap and whose velocities differ by less than this are one
// vehicle, m/s.
constexpr double kSameMotionVelocityMps = 0.3;

// For tracks ordered oldest first: true for each track that duplicates another. A track whose centre lies
// inside the length_m x width_m rectangle of an older track kept before it is the duplicate. Two confirmed
// tracks whose velocities differ by less than kSameMotionVelocityMps, the younger's centre within the older's
// rectangle grown to 2 length_m x 2 width_m (two vehicles of the model's size that close would overlap), are
// two fits on two parts of one vehicle (a tugger's cab and its load side by side, a forklift's body and its
// load one behind the other): the one with fewer support points is the duplicate, the older on a tie. A
// duplicate is compared with no later track.
std::vector<bool> FindDuplicateTracks(const std::vector<TrackFootprint>& oldest_first, double length_m,
                                      double width_m);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_TRACK_DUPLICATES_H_
