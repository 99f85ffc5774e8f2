#include "services/inventory_mapping/service/map_renderer.h"

#include <cstdint>
#include <ostream>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace rackscan::inventory {
namespace {

using ::testing::HasSubstr;

MapRenderInput OneBoxAndATrajectory() {
  MapRenderInput input;
  ItemRecord item;
  item.object_id = 1;
  item.cuboid.center_m = Eigen::Vector3d(2.0, 3.0, 0.5);
  item.cuboid.size_m = Eigen::Vector3d(0.5, 0.5, 0.4);
  input.items.push_back(item);
  for (double x : {0.0, 1.0, 2.0}) {
    PoseSample pose;
    pose.vehicle_id = "agv-1";
    pose.pose.x_m = x;
    input.poses.push_back(pose);
  }
  return input;
}

// A colour as OpenCV decodes it: blue, green, red.
struct Bgr {
  int b, g, r;
  bool operator==(const Bgr& other) const { return b == other.b && g == other.g && r == other.r; }
};

void PrintTo(const Bgr& colour, std::ostream* os) {
  *os << "(b " << colour.b << ", g " << colour.g << ", r " << colour.r << ")";
}

// One of everything the map draws, each away from the others: a rack, a counted box, an uncertain area of each
// kind, and two vehicles' trajectories.
MapRenderInput OneOfEachLayer() {
  MapRenderInput input;
  LayoutRack rack;
  rack.rack = "A-01";
  rack.footprint.center_m = Eigen::Vector3d(0.0, 6.0, 1.0);
  rack.footprint.size_m = Eigen::Vector3d(2.0, 1.0, 2.0);  // x -1..1, y 5.5..6.5
  input.layout.racks.push_back(rack);
  ItemRecord item;
  item.object_id = 1;
  item.cuboid.center_m = Eigen::Vector3d(2.0, 3.0, 0.5);
  item.cuboid.size_m = Eigen::Vector3d(0.5, 0.5, 0.4);
  input.items.push_back(item);
  UncertainAreaRecord detection;
  detection.area_id = -1;
  detection.kind = UncertaintyKind::kDetection;
  detection.cuboid.center_m = Eigen::Vector3d(5.0, 3.0, 0.5);
  detection.cuboid.size_m = Eigen::Vector3d(1.0, 1.0, 0.4);  // outline at x 4.5, 5.5 and y 2.5, 3.5
  input.uncertain.push_back(detection);
  UncertainAreaRecord position = detection;
  position.area_id = -2;
  position.kind = UncertaintyKind::kPosition;
  position.cuboid.center_m = Eigen::Vector3d(5.0, 6.0, 0.5);  // outline at x 4.5, 5.5 and y 5.5, 6.5
  input.uncertain.push_back(position);
  for (const auto& [vehicle, x0] : {std::pair{"agv-1", 0.0}, {"agv-2", 4.0}}) {
    for (double dx : {0.0, 1.0, 2.0}) {  // along y = 0, from x0 to x0 + 2
      PoseSample pose;
      pose.vehicle_id = vehicle;
      pose.pose.x_m = x0 + dx;
      input.poses.push_back(pose);
    }
  }
  return input;
}

// The map is the warehouse's extent (rack corners x -1..1, y 5.5..6.5; box and area centres; poses x 0..6,
// y 0) widened by a 2 m margin: x -3..8, y -2..8.5, so at 100 px/m it is 1100 x 1050 px, and the world point
// (x, y) is the pixel in column (x + 3) * 100, row (8.5 - y) * 100 (north up).
constexpr double kPixelsPerMetre = 100.0;
constexpr double kMapMinXM = -3.0;
constexpr double kMapMaxYM = 8.5;

Bgr ColourAt(const cv::Mat& image, double x_m, double y_m) {
  const int column = static_cast<int>((x_m - kMapMinXM) * kPixelsPerMetre);
  const int row = static_cast<int>((kMapMaxYM - y_m) * kPixelsPerMetre);
  const cv::Vec3b pixel = image.at<cv::Vec3b>(row, column);
  return {pixel[0], pixel[1], pixel[2]};
}

// Each layer is drawn where the world-to-pixel mapping puts it, in its colour of map_renderer.h (racks grey,
// counted boxes green, uncertain in detection white, in position dark grey, trajectories red with one shade
// per vehicle; the exact values are map_renderer.cc's), on the dark background. The points looked at are inside
// filled shapes or on the middle of outlines and lines, away from their anti-aliased edges.
TEST(MapRendererTest, DrawsEachLayerWhereItIsInItsColour) {
  const absl::StatusOr<std::string> png = RenderMapPng(OneOfEachLayer(), kPixelsPerMetre);
  ASSERT_TRUE(png.ok()) << png.status();
  ASSERT_EQ(png->substr(0, 8), "\x89PNG\r\n\x1a\n") << "not a PNG signature";
  const std::vector<uint8_t> bytes(png->begin(), png->end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << "not a PNG OpenCV decodes";
  ASSERT_EQ(image.cols, 1100);
  ASSERT_EQ(image.rows, 1050);
  EXPECT_EQ(ColourAt(image, 0.0, 6.0), (Bgr{120, 120, 120})) << "the rack, filled";
  EXPECT_EQ(ColourAt(image, 2.0, 3.0), (Bgr{60, 200, 60})) << "the counted box, filled";
  EXPECT_EQ(ColourAt(image, 5.5, 3.0), (Bgr{245, 245, 245})) << "the east side of the area uncertain in detection";
  EXPECT_EQ(ColourAt(image, 5.0, 2.5), (Bgr{245, 245, 245})) << "the south side of the area uncertain in detection";
  EXPECT_EQ(ColourAt(image, 4.5, 6.0), (Bgr{150, 150, 150})) << "the west side of the area uncertain in position";
  EXPECT_EQ(ColourAt(image, 5.0, 6.5), (Bgr{150, 150, 150})) << "the north side of the area uncertain in position";
  EXPECT_EQ(ColourAt(image, 1.0, 0.0), (Bgr{40, 40, 230})) << "agv-1's trajectory";
  EXPECT_EQ(ColourAt(image, 5.0, 0.0), (Bgr{100, 40, 190})) << "agv-2's trajectory, another shade of red";
  EXPECT_EQ(ColourAt(image, 7.5, -1.5), (Bgr{40, 40, 40})) << "the background, far from everything";
  EXPECT_EQ(ColourAt(image, 3.0, 1.5), (Bgr{40, 40, 40})) << "the background between the box and the path";
}

// A pose from a localisation glitch (sensing admits up to 1e7 m) is left out of the frame the warehouse sets,
// so the session's map still renders at its usual size (until 2026-12-25 every render of it failed).
TEST(MapRendererTest, APoseFarOutsideTheWarehouseDoesNotWidenTheMap) {
  const absl::StatusOr<std::string> usual = RenderMapPng(OneBoxAndATrajectory(), 20.0);
  ASSERT_TRUE(usual.ok()) << usual.status();
  MapRenderInput input = OneBoxAndATrajectory();
  input.poses[1].pose.x_m = 9e6;
  const absl::StatusOr<std::string> png = RenderMapPng(input, 20.0);
  ASSERT_TRUE(png.ok()) << png.status();
  // Same size: the PNG header's width and height (bytes 16..23) are those of the usual map.
  EXPECT_EQ(png->substr(16, 8), usual->substr(16, 8));
}

// With nothing but trajectories, a pose a million kilometres away makes a map too large to draw: a clear
// error, not an int overflow.
TEST(MapRendererTest, ATrajectoryAloneTooLargeToDrawIsAClearError) {
  MapRenderInput input = OneBoxAndATrajectory();
  input.items.clear();
  input.poses[1].pose.x_m = 1e9;
  const absl::StatusOr<std::string> png = RenderMapPng(input, 20.0);
  EXPECT_EQ(png.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(png.status().message(), HasSubstr("far outside the warehouse"));
}

}  // namespace
}  // namespace rackscan::inventory
