#include "services/vehicle_detection/virtual_scan_ray_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rackscan::vehicle_detection {

double VirtualScanRayModel::LogLikelihood(const Pose2& vehicle_map, const ScanEvidence& evidence) const {
  const VirtualScan* scan = evidence.virtual_scan;
  if (scan == nullptr) return kImpossibleLogLikelihood;
  const Pose2 vehicle = evidence.map_from_vehicle.Inverse().Compose(vehicle_map);  // In the scan's frame.
  const double half_delta = 0.5 * options_.surface_thickness_m;
  const double hx = 0.5 * options_.length_m;
  const double hy = 0.5 * options_.width_m;
  const double ox = hx + half_delta + options_.outside_margin_m;
  const double oy = hy + half_delta + options_.outside_margin_m;
  const Pose2 box_from_scan = vehicle.Inverse();
  const Eigen::Vector2d origin_box = box_from_scan.Apply(Eigen::Vector2d::Zero());
  if (std::abs(origin_box.x()) <= ox && std::abs(origin_box.y()) <= oy) return kImpossibleLogLikelihood;

  // Azimuth span of the grown rectangle around its centre's azimuth.
  const double center_azimuth = std::atan2(vehicle.y_m, vehicle.x_m);
  double low = 0.0;
  double high = 0.0;
  for (int corner = 0; corner < 4; ++corner) {
    const Eigen::Vector2d local((corner & 1) ? ox : -ox, (corner & 2) ? oy : -oy);
    const Eigen::Vector2d p = vehicle.Apply(local);
    const double d = WrapAngleRad(std::atan2(p.y(), p.x()) - center_azimuth);
    low = std::min(low, d);
    high = std::max(high, d);
  }
  const int num_segments = scan->num_segments();
  const double segment_width = 2.0 * M_PI / num_segments;
  const int first = scan->SegmentOf(center_azimuth + low);
  const int count = static_cast<int>(std::ceil((high - low) / segment_width)) + 1;
  const double c = std::cos(box_from_scan.yaw_rad);
  const double s = std::sin(box_from_scan.yaw_rad);

  double sum = 0.0;
  for (int k = 0; k < count; ++k) {
    const int segment = (first + k) % num_segments;
    const double azimuth = scan->SegmentAzimuthRad(segment);
    const Eigen::Vector2d direction(c * std::cos(azimuth) - s * std::sin(azimuth),
                                    s * std::cos(azimuth) + c * std::sin(azimuth));
    double outer_in = 0, outer_out = 0;
    if (!IntersectRayWithBox<2>(origin_box, direction, Eigen::Vector2d(ox, oy), &outer_in, &outer_out)) continue;
    const double z = scan->nearest_range_m(segment);
    double body_in = 0, body_out = 0;
    if (IntersectRayWithBox<2>(origin_box, direction, Eigen::Vector2d(hx, hy), &body_in, &body_out)) {
      if (z < outer_in) {
        sum += options_.ray_occluded_score;
      } else if (z < body_in - half_delta) {
        sum += options_.ray_outside_score;
      } else if (z <= body_in + half_delta) {
        sum += options_.ray_surface_score;
      } else {
        sum += options_.ray_inside_score;
      }
    } else if (z >= outer_in && z <= outer_out) {
      sum += options_.ray_outside_score;
    } else if (z < outer_in) {
      sum += options_.ray_occluded_score;
    }
  }
  return sum;
}

}  // namespace rackscan::vehicle_detection
