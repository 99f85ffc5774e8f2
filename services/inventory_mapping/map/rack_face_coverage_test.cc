#include "services/inventory_mapping/map/rack_face_coverage.h"

#include <gtest/gtest.h>

namespace rackscan::mapping {
namespace {

// A rack footprint 4 m along x, 1 m deep, 2 m high, centred at (x, y).
Cuboid Rack(double x_m, double y_m) {
  Cuboid rack;
  rack.center_m = Eigen::Vector3d(x_m, y_m, 1.0);
  rack.size_m = Eigen::Vector3d(4.0, 1.0, 2.0);
  return rack;
}

// A camera at (x, y, 1 m) looking along world +y (OpenCV axes: x right = world +x, y down = world -z).
Rigid3 CameraLookingAlongPlusY(double x_m, double y_m) {
  Rigid3 world_from_camera = Rigid3::Identity();
  Eigen::Matrix3d axes;
  axes.col(0) = Eigen::Vector3d::UnitX();
  axes.col(1) = -Eigen::Vector3d::UnitZ();
  axes.col(2) = Eigen::Vector3d::UnitY();
  world_from_camera.linear() = axes;
  world_from_camera.translation() = Eigen::Vector3d(x_m, y_m, 1.0);
  return world_from_camera;
}

TEST(RackFaceCoverageTest, CameraInFrontSeesTheNearFaceOnly) {
  absl::StatusOr<RackFaceCoverage> coverage = RackFaceCoverage::Create({Rack(0.0, 3.0)}, FaceCoverageOptions{});
  ASSERT_TRUE(coverage.ok()) << coverage.status();
  ASSERT_EQ(coverage->segments(), 16);  // two faces of 4 m in 0.5 m segments
  const int fresh = coverage->Observe(CameraLookingAlongPlusY(0.0, 0.0), depth::PinholeIntrinsics{});
  // The near face (y = 2.5, normal -y) is 2.5 m away and wide in view: all 8 of its segments are seen.
  EXPECT_EQ(fresh, 8);
  EXPECT_DOUBLE_EQ(coverage->coverage(), 0.5);
  for (const FaceSegment& segment : coverage->face_segments()) EXPECT_NEAR(std::abs(segment.normal.y()), 1.0, 1e-12);
  // Seeing the same again adds nothing.
  EXPECT_EQ(coverage->Observe(CameraLookingAlongPlusY(0.0, 0.0), depth::PinholeIntrinsics{}), 0);
}

TEST(RackFaceCoverageTest, FacesBehindOrBeyondRangeAreNotSeen) {
  FaceCoverageOptions options;
  options.max_range_m = 2.0;
  absl::StatusOr<RackFaceCoverage> coverage = RackFaceCoverage::Create({Rack(0.0, 3.0)}, options);
  ASSERT_TRUE(coverage.ok());
  EXPECT_EQ(coverage->Observe(CameraLookingAlongPlusY(0.0, 0.0), depth::PinholeIntrinsics{}), 0);
  // Beyond the rack, looking away from it.
  EXPECT_EQ(coverage->Observe(CameraLookingAlongPlusY(0.0, 4.0), depth::PinholeIntrinsics{}), 0);
  EXPECT_EQ(coverage->seen(), 0);
}

TEST(RackFaceCoverageTest, BackToBackSidesHaveNoSegmentsAndRacksOcclude) {
  // Two racks back to back (y = 3 and y = 4) and a third behind them at y = 7.
  absl::StatusOr<RackFaceCoverage> coverage =
      RackFaceCoverage::Create({Rack(0.0, 3.0), Rack(0.0, 4.0), Rack(0.0, 7.0)}, FaceCoverageOptions{});
  ASSERT_TRUE(coverage.ok());
  EXPECT_EQ(coverage->segments(), 8 + 8 + 16);
  FaceCoverageOptions far;
  far.max_range_m = 20.0;
  absl::StatusOr<RackFaceCoverage> far_coverage =
      RackFaceCoverage::Create({Rack(0.0, 3.0), Rack(0.0, 4.0), Rack(0.0, 7.0)}, far);
  ASSERT_TRUE(far_coverage.ok());
  far_coverage->Observe(CameraLookingAlongPlusY(0.0, 0.0), depth::PinholeIntrinsics{});
  // Only the first rack's near face is visible; the third rack is hidden behind the pair.
  EXPECT_EQ(far_coverage->seen(), 8);
  // From the aisle between the pair and the third rack, 1.5 m from its near face, the 90-degree view holds
  // the six middle segments of it (the outer two lie 49 degrees off the axis).
  EXPECT_EQ(far_coverage->Observe(CameraLookingAlongPlusY(0.0, 5.0), depth::PinholeIntrinsics{}), 6);
}

TEST(RackFaceCoverageTest, BadOptionsAndRacksAreRejected) {
  FaceCoverageOptions options;
  options.segment_length_m = 0.0;
  EXPECT_EQ(RackFaceCoverage::Create({Rack(0.0, 3.0)}, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  Cuboid flat = Rack(0.0, 3.0);
  flat.size_m.y() = 0.0;
  EXPECT_EQ(RackFaceCoverage::Create({flat}, FaceCoverageOptions{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  absl::StatusOr<RackFaceCoverage> empty = RackFaceCoverage::Create({}, FaceCoverageOptions{});
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->coverage(), 0.0);
}

}  // namespace
}  // namespace rackscan::mapping
