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
    for (const size_t k : kept) {
      const TrackFootprint& older = oldest_first[k];
      const Eigen::Vector2d older_centre(older.pose_map.x_m, older.pose_map.y_m);
      const bool same_motion = track.confirmed && older.confirmed && (centre - older_centre).norm() < 0.5 * length_m &&
                               (track.velocity_mps - older.velocity_mps).norm() < kSameMotionVelocityMps;
      if (same_motion || InsideRectangle(older.pose_map, 0.5 * length_m, 0.5 * width_m, centre)) {
        duplicate[i] = true;
        break;
      }
    }
    if (!duplicate[i]) kept.push_back(i);
  }
  return duplicate;
}

}  // namespace rackscan::vehicle_detection
