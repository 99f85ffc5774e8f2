#include "services/simulator/route_path.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::sim {
namespace {

constexpr double kMinSegmentM = 1e-6;
constexpr double kArcSampleSpacingM = 0.1;  // spacing of the points that sample each fillet arc
constexpr double kStraightTurnRad = 1e-6;   // corners flatter than this get no fillet

// Appends the fillet of corner b (between a -> b and b -> c) to `out`, or b itself when there is no fillet.
void AppendCorner(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, double radius_m,
                  std::vector<Eigen::Vector2d>* out) {
  const Eigen::Vector2d u = (b - a).normalized();
  const Eigen::Vector2d v = (c - b).normalized();
  const double cross = u.x() * v.y() - u.y() * v.x();
  const double turn_rad = std::atan2(cross, u.dot(v));  // signed turn angle, left positive
  if (std::abs(turn_rad) < kStraightTurnRad || radius_m <= 0.0 || std::abs(turn_rad) > M_PI - 1e-3) {
    out->push_back(b);
    return;
  }
  const double max_tangent_m = 0.5 * std::min((b - a).norm(), (c - b).norm());
  double tangent_m = radius_m * std::tan(0.5 * std::abs(turn_rad));
  if (tangent_m > max_tangent_m) {
    radius_m *= max_tangent_m / tangent_m;
    tangent_m = max_tangent_m;
  }
  const Eigen::Vector2d start = b - tangent_m * u;
  const double side = turn_rad > 0 ? 1.0 : -1.0;
  const Eigen::Vector2d normal(-u.y() * side, u.x() * side);
  const Eigen::Vector2d centre = start + radius_m * normal;
  const double arc_m = radius_m * std::abs(turn_rad);
  const int samples = std::max(2, static_cast<int>(std::ceil(arc_m / kArcSampleSpacingM)));
  const Eigen::Vector2d r0 = start - centre;
  for (int i = 0; i <= samples; ++i) {
    const double angle = side * std::abs(turn_rad) * i / samples;
    const double ca = std::cos(angle);
    const double sa = std::sin(angle);
    out->push_back(centre + Eigen::Vector2d(ca * r0.x() - sa * r0.y(), sa * r0.x() + ca * r0.y()));
  }
}

}  // namespace

absl::StatusOr<RoutePath> RoutePath::Create(const std::vector<Eigen::Vector2d>& waypoints, bool closed,
                                            double corner_radius_m) {
  if (waypoints.size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat("a route needs at least 2 waypoints, got ", waypoints.size()));
  }
  if (!std::isfinite(corner_radius_m) || corner_radius_m < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("corner_radius_m must be >= 0, got ", corner_radius_m));
  }
  for (size_t i = 0; i < waypoints.size(); ++i) {
    if (!waypoints[i].allFinite()) return absl::InvalidArgumentError(absl::StrCat("waypoint ", i, " is not finite"));
    if (i + 1 < waypoints.size() && (waypoints[i + 1] - waypoints[i]).norm() < kMinSegmentM) {
      return absl::InvalidArgumentError(absl::StrCat("waypoints ", i, " and ", i + 1, " coincide"));
    }
  }
  std::vector<Eigen::Vector2d> corners = waypoints;
  if (closed && (corners.front() - corners.back()).norm() < kMinSegmentM) corners.pop_back();
  if (corners.size() < 2) return absl::InvalidArgumentError("a route needs at least 2 distinct waypoints");
  std::vector<Eigen::Vector2d> points;
  const size_t n = corners.size();
  if (closed) {
    for (size_t i = 0; i < n; ++i) {
      AppendCorner(corners[(i + n - 1) % n], corners[i], corners[(i + 1) % n], corner_radius_m, &points);
    }
    points.push_back(points.front());
  } else {
    points.push_back(corners.front());
    for (size_t i = 1; i + 1 < n; ++i) AppendCorner(corners[i - 1], corners[i], corners[i + 1], corner_radius_m, &points);
    points.push_back(corners.back());
  }
  // Drop duplicates that fillets meeting at a segment midpoint can produce.
  std::vector<Eigen::Vector2d> unique_points;
  for (const Eigen::Vector2d& p : points) {
    if (unique_points.empty() || (p - unique_points.back()).norm() > kMinSegmentM) unique_points.push_back(p);
  }
  points = std::move(unique_points);
  if (points.size() < 2) return absl::InvalidArgumentError("the route has zero length");
  RoutePath path;
  path.closed_ = closed;
  path.cumulative_m_.reserve(points.size());
  double total_m = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i > 0) total_m += (points[i] - points[i - 1]).norm();
    path.cumulative_m_.push_back(total_m);
  }
  path.points_ = std::move(points);
  return path;
}

double RoutePath::Wrap(double s_m) const {
  const double length = length_m();
  if (closed_) {
    s_m = std::fmod(s_m, length);
    if (s_m < 0.0) s_m += length;
    return s_m;
  }
  return std::clamp(s_m, 0.0, length);
}

size_t RoutePath::SegmentAt(double s_m) const {
  auto it = std::upper_bound(cumulative_m_.begin(), cumulative_m_.end(), s_m);
  size_t index = static_cast<size_t>(std::distance(cumulative_m_.begin(), it));
  if (index == 0) index = 1;
  if (index >= points_.size()) index = points_.size() - 1;
  return index - 1;
}

Eigen::Vector2d RoutePath::PointAt(double s_m) const {
  s_m = Wrap(s_m);
  const size_t i = SegmentAt(s_m);
  const double span = cumulative_m_[i + 1] - cumulative_m_[i];
  const double t = span > 0.0 ? (s_m - cumulative_m_[i]) / span : 0.0;
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

double RoutePath::HeadingAt(double s_m) const {
  s_m = Wrap(s_m);
  const size_t i = SegmentAt(s_m);
  const Eigen::Vector2d d = points_[i + 1] - points_[i];
  return std::atan2(d.y(), d.x());
}

Pose2 RoutePath::PoseAt(double s_m) const {
  const Eigen::Vector2d p = PointAt(s_m);
  return Pose2{p.x(), p.y(), HeadingAt(s_m)};
}

double RoutePath::NearestArcLength(const Eigen::Vector2d& point, double search_from_m,
                                   double search_window_m) const {
  double best_s = 0.0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    const double s0 = cumulative_m_[i];
    const double s1 = cumulative_m_[i + 1];
    if (search_window_m > 0.0) {
      double delta = 0.5 * (s0 + s1) - search_from_m;
      if (closed_) delta = std::remainder(delta, length_m());
      if (std::abs(delta) > search_window_m + (s1 - s0)) continue;
    }
    const Eigen::Vector2d d = points_[i + 1] - points_[i];
    const double span2 = d.squaredNorm();
    const double t = span2 > 0.0 ? std::clamp((point - points_[i]).dot(d) / span2, 0.0, 1.0) : 0.0;
    const double d2 = (points_[i] + t * d - point).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_s = s0 + t * (s1 - s0);
    }
  }
  return best_s;
}

}  // namespace rackscan::sim
