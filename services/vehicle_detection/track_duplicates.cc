#include "services/vehicle_detection/track_duplicates.h"

#include <cmath>

namespace rackscan::vehicle_detection {

bool InsideRectangle(const Pose2& pose, double hx, double hy, const Eigen::Vector2d& point) {
  const Eigen::Vector2d local = pose.Inverse().Apply(point);
  return std::abs(local.x()) <= hx && std::abs(local.y()) <= hy;
}

std::vector<bool> FindDuplicateTracks(const std::vector<TrackFootprint>& oldest_first, double length_m,
                                      double width_m) {
  std::vector<bool> duplicate(oldest_first.size(), false);
  std::vector<size_t> kept;
  for (size_t i = 0; i < oldest_first.size(); ++i) {
    const TrackFootprint& track = oldest_first[i];
    const Eigen::Vector2d centre(track.pose_map.x_m, track.pose_map.y_m);
    bool took_older_place = false;
    for (size_t& k : kept) {
      const TrackFootprint& older = oldest_first[k];
      const bool same_motion = track.confirmed && older.confirmed &&
                               InsideRectangle(older.pose_map, length_m, width_m, centre) &&
                               (track.velocity_mps - older.velocity_mps).norm() < kSameMotionVelocityMps;
      if (InsideRectangle(older.pose_map, 0.5 * length_m, 0.5 * width_m, centre)) {
        duplicate[i] = true;
        break;
      }
      if (same_motion) {
        if (track.support_points > older.support_points) {
          duplicate[k] = true;
          k = i;
          took_older_place = true;
        } else {
          duplicate[i] = true;
        }
        break;
      }
    }
    if (!duplicate[i] && !took_older_place) kept.push_back(i);
  }
  return duplicate;
}

}  // namespace rackscan::vehicle_detection
