#include "services/inventory_mapping/service/map_renderer.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan::inventory {
namespace {

constexpr double kMarginM = 2.0;
constexpr int kMaxSidePx = 8000;
// How far beyond the warehouse's racks, locations, boxes and areas a trajectory still widens the map, metres.
constexpr double kMaxTrajectoryReachM = 100.0;
const cv::Scalar kBackground(40, 40, 40);
const cv::Scalar kRack(120, 120, 120);
const cv::Scalar kItem(60, 200, 60);
const cv::Scalar kUncertainDetection(245, 245, 245);
const cv::Scalar kUncertainPosition(150, 150, 150);

std::vector<cv::Point2d> Corners(const Cuboid& cuboid) {
  const double c = std::cos(cuboid.yaw_rad), s = std::sin(cuboid.yaw_rad);
  const double hx = cuboid.size_m.x() / 2, hy = cuboid.size_m.y() / 2;
  std::vector<cv::Point2d> corners;
  for (const auto& [dx, dy] : {std::pair{hx, hy}, {-hx, hy}, {-hx, -hy}, {hx, -hy}}) {
    corners.emplace_back(cuboid.center_m.x() + c * dx - s * dy, cuboid.center_m.y() + s * dx + c * dy);
  }
  return corners;
}

}  // namespace

absl::StatusOr<std::string> RenderMapPng(const MapRenderInput& input, double pixels_per_metre) {
  if (!(pixels_per_metre >= 1 && pixels_per_metre <= 200)) {
    return absl::InvalidArgumentError(absl::StrCat("pixels_per_metre must be in [1, 200], got ", pixels_per_metre));
  }
  double min_x = 1e9, min_y = 1e9, max_x = -1e9, max_y = -1e9;
  auto extend = [&](double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
    max_x = std::max(max_x, x);
    max_y = std::max(max_y, y);
  };
  for (const LayoutRack& rack : input.layout.racks) {
    for (const cv::Point2d& p : Corners(rack.footprint)) extend(p.x, p.y);
  }
  for (const LayoutLocation& location : input.layout.locations) {
    for (const cv::Point2d& p : Corners(location.cuboid)) extend(p.x, p.y);
  }
  for (const ItemRecord& item : input.items) extend(item.cuboid.center_m.x(), item.cuboid.center_m.y());
  for (const UncertainAreaRecord& area : input.uncertain) extend(area.cuboid.center_m.x(), area.cuboid.center_m.y());
  // The warehouse (racks, locations, boxes, areas) frames the map; the trajectories widen it by at most
  // kMaxTrajectoryReachM, so that one pose from a localisation glitch (sensing admits up to 1e7 m) cannot make
  // every render of the session fail (found in review). Poses beyond are drawn clipped at the edge.
  const bool framed = min_x <= max_x;
  const double frame_min_x = min_x, frame_min_y = min_y, frame_max_x = max_x, frame_max_y = max_y;
  for (const PoseSample& pose : input.poses) {
    const bool far_out = pose.pose.x_m < frame_min_x - kMaxTrajectoryReachM ||
                         pose.pose.x_m > frame_max_x + kMaxTrajectoryReachM ||
                         pose.pose.y_m < frame_min_y - kMaxTrajectoryReachM ||
                         pose.pose.y_m > frame_max_y + kMaxTrajectoryReachM;
    if (framed && far_out) continue;
    extend(pose.pose.x_m, pose.pose.y_m);
  }
  if (min_x > max_x) {  // nothing to draw: a small empty map
    min_x = min_y = 0;
    max_x = max_y = 10;
  }
  min_x -= kMarginM;
  min_y -= kMarginM;
  max_x += kMarginM;
  max_y += kMarginM;
  // Sizes are compared as doubles before any cast: a pose far away (1e9 m) must not overflow an int.
  const double width_px = std::ceil((max_x - min_x) * pixels_per_metre);
  const double height_px = std::ceil((max_y - min_y) * pixels_per_metre);
  if (!(width_px <= kMaxSidePx && height_px <= kMaxSidePx)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the map would be ", width_px, " x ", height_px, " px (", max_x - min_x, " x ", max_y - min_y,
        " m) for at most ", kMaxSidePx, " px a side; lower pixels_per_metre, or look for a stored pose or box far "
        "outside the warehouse"));
  }
  const int width = static_cast<int>(width_px);
  const int height = static_cast<int>(height_px);
  cv::Mat image(height, width, CV_8UC3, kBackground);
  auto to_pixel = [&](double x, double y) {
    return cv::Point(static_cast<int>((x - min_x) * pixels_per_metre), static_cast<int>((max_y - y) * pixels_per_metre));
  };
  auto fill = [&](const Cuboid& cuboid, const cv::Scalar& colour, bool filled) {
    std::vector<cv::Point> polygon;
    for (const cv::Point2d& p : Corners(cuboid)) polygon.push_back(to_pixel(p.x, p.y));
    if (filled) {
      cv::fillConvexPoly(image, polygon, colour, cv::LINE_AA);
    } else {
      cv::polylines(image, polygon, true, colour, std::max(1, static_cast<int>(pixels_per_metre / 20)), cv::LINE_AA);
    }
  };
  for (const LayoutRack& rack : input.layout.racks) fill(rack.footprint, kRack, true);
  if (input.layout.racks.empty()) {
    for (const LayoutLocation& location : input.layout.locations) fill(location.cuboid, kRack, false);
  }
  for (const ItemRecord& item : input.items) fill(item.cuboid, kItem, true);
  for (const UncertainAreaRecord& area : input.uncertain) {
    fill(area.cuboid, area.kind == UncertaintyKind::kPosition ? kUncertainPosition : kUncertainDetection, false);
  }
  std::map<std::string, std::vector<cv::Point>> trajectories;
  for (const PoseSample& pose : input.poses) trajectories[pose.vehicle_id].push_back(to_pixel(pose.pose.x_m, pose.pose.y_m));
  int shade = 0;
  for (const auto& [vehicle, points] : trajectories) {
    const cv::Scalar colour(40 + 60 * (shade % 3), 40, 230 - 40 * (shade % 3));
    cv::polylines(image, points, false, colour, std::max(1, static_cast<int>(pixels_per_metre / 15)), cv::LINE_AA);
    ++shade;
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) return absl::InternalError("PNG encoding failed");
  return std::string(png.begin(), png.end());
}

}  // namespace rackscan::inventory
