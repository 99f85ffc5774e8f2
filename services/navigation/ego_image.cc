#include "services/navigation/ego_image.h"

#include <algorithm>
#include <cmath>

namespace rackscan::navigation {

EgoImage::EgoImage(const EgoImageOptions& options, const Pose2& vehicle_pose)
    : options_(options),
      vehicle_pose_(vehicle_pose),
      vehicle_from_world_(vehicle_pose.Inverse()),
      data_(static_cast<size_t>(kChannels) * options.size_px * options.size_px, 0.0f) {}

float EgoImage::at(int channel, int row, int column) const {
  return data_[(static_cast<size_t>(channel) * options_.size_px + row) * options_.size_px + column];
}

bool EgoImage::VehicleToPixel(const Eigen::Vector2d& vehicle, int* row, int* column) const {
  const double half = options_.size_px / 2.0;
  // Forward (+x) is up (smaller rows), left (+y) is towards column 0.
  const double r = half - vehicle.x() / options_.metres_per_pixel;
  const double c = half - vehicle.y() / options_.metres_per_pixel;
  if (!(r >= 0 && r < options_.size_px && c >= 0 && c < options_.size_px)) return false;
  *row = static_cast<int>(r);
  *column = static_cast<int>(c);
  return true;
}

bool EgoImage::WorldToPixel(const Eigen::Vector2d& world, int* row, int* column) const {
  return VehicleToPixel(vehicle_from_world_.Apply(world), row, column);
}

Eigen::Vector2d EgoImage::PixelToWorld(int row, int column) const {
  const double half = options_.size_px / 2.0;
  const Eigen::Vector2d vehicle((half - (row + 0.5)) * options_.metres_per_pixel,
                                (half - (column + 0.5)) * options_.metres_per_pixel);
  return vehicle_pose_.Apply(vehicle);
}

void EgoImage::Set(int channel, int row, int column) {
  data_[(static_cast<size_t>(channel) * options_.size_px + row) * options_.size_px + column] = 1.0f;
}

void EgoImage::DrawWorldPoints(int channel, const std::vector<Eigen::Vector2d>& points_world) {
  int row = 0;
  int column = 0;
  for (const Eigen::Vector2d& point : points_world) {
    if (WorldToPixel(point, &row, &column)) Set(channel, row, column);
  }
}

void EgoImage::DrawWorldRectangle(int channel, const Eigen::Vector2d& center, double length_m, double width_m,
                                  double yaw_rad) {
  // Visit only the pixels of the rectangle's bounding circle.
  const double radius_m = 0.5 * std::hypot(length_m, width_m);
  const Eigen::Vector2d center_vehicle = vehicle_from_world_.Apply(center);
  const double half = options_.size_px / 2.0;
  const double r0 = half - center_vehicle.x() / options_.metres_per_pixel;
  const double c0 = half - center_vehicle.y() / options_.metres_per_pixel;
  const double radius_px = radius_m / options_.metres_per_pixel + 1.0;
  const int row_min = std::max(0, static_cast<int>(std::floor(r0 - radius_px)));
  const int row_max = std::min(options_.size_px - 1, static_cast<int>(std::ceil(r0 + radius_px)));
  const int column_min = std::max(0, static_cast<int>(std::floor(c0 - radius_px)));
  const int column_max = std::min(options_.size_px - 1, static_cast<int>(std::ceil(c0 + radius_px)));
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  for (int row = row_min; row <= row_max; ++row) {
    for (int column = column_min; column <= column_max; ++column) {
      const Eigen::Vector2d d = PixelToWorld(row, column) - center;
      const double along = c * d.x() + s * d.y();
      const double across = -s * d.x() + c * d.y();
      if (std::fabs(along) <= length_m / 2 && std::fabs(across) <= width_m / 2) Set(channel, row, column);
    }
  }
}

namespace {

// Clips the segment [*a, *b] to the disc; false when no part of it lies inside (or an end is not finite).
// A segment wholly inside is left exactly as it was.
bool ClipSegmentToDisc(const Eigen::Vector2d& centre, double radius, Eigen::Vector2d* a, Eigen::Vector2d* b) {
  if (!a->allFinite() || !b->allFinite()) return false;
  const Eigen::Vector2d d = *b - *a;
  const Eigen::Vector2d f = *a - centre;
  const double r2 = radius * radius;
  if (f.squaredNorm() <= r2 && (*b - centre).squaredNorm() <= r2) return true;
  const double qa = d.squaredNorm();
  if (qa == 0.0) return false;  // a single point, outside
  const double qb = 2.0 * f.dot(d);
  const double qc = f.squaredNorm() - r2;
  const double discriminant = qb * qb - 4.0 * qa * qc;
  if (discriminant < 0.0) return false;
  const double root = std::sqrt(discriminant);
  const double t0 = std::max(0.0, (-qb - root) / (2.0 * qa));
  const double t1 = std::min(1.0, (-qb + root) / (2.0 * qa));
  if (t0 > t1) return false;
  const Eigen::Vector2d start = *a;
  *a = start + t0 * d;
  *b = start + t1 * d;
  return true;
}

}  // namespace

void EgoImage::DrawWorldPolyline(int channel, const std::vector<Eigen::Vector2d>& points_world) {
  const double step_m = options_.metres_per_pixel / 2;
  // Only what lies within the circle through the image's corners can mark a pixel; clipping to it keeps the
  // work bounded by the image, however long a segment is (a pose that jumps by kilometres, say).
  const Eigen::Vector2d centre(vehicle_pose_.x_m, vehicle_pose_.y_m);
  const double image_radius_m = std::sqrt(2.0) * (options_.size_px / 2.0 + 1.0) * options_.metres_per_pixel;
  for (size_t i = 0; i + 1 < points_world.size(); ++i) {
    Eigen::Vector2d a = points_world[i];
    Eigen::Vector2d b = points_world[i + 1];
    if (!ClipSegmentToDisc(centre, image_radius_m, &a, &b)) continue;
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_m)));
    for (int k = 0; k <= steps; ++k) {
      int row = 0;
      int column = 0;
      if (WorldToPixel(a + (b - a) * (static_cast<double>(k) / steps), &row, &column)) Set(channel, row, column);
    }
  }
  if (points_world.size() == 1) DrawWorldPoints(channel, points_world);
}

}  // namespace rackscan::navigation
