#include "services/inventory_mapping/depth/lidar_depth_projector.h"

#include <cmath>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>

#include "gtest/gtest.h"

namespace rackscan::depth {
namespace {

// A forward-looking camera 0.3 m ahead of the vehicle origin and 1.2 m up, OpenCV axes.
Rigid3 CameraFromVehicle() {
  Rigid3 vehicle_from_camera = Rigid3::Identity();
  Eigen::Matrix3d body_from_optical;
  body_from_optical << 0, 0, 1,  //
      -1, 0, 0,                  //
      0, -1, 0;
  vehicle_from_camera.linear() = body_from_optical;
  vehicle_from_camera.translation() = Eigen::Vector3d(0.3, 0.0, 1.2);
  return vehicle_from_camera.inverse();
}

std::unique_ptr<LidarDepthProjector> MakeProjector(const LidarDepthOptions& options,
                                                   const Rigid3& camera_from_vehicle = CameraFromVehicle()) {
  absl::StatusOr<std::unique_ptr<LidarDepthProjector>> projector =
      LidarDepthProjector::Create(PinholeIntrinsics(), camera_from_vehicle, options);
  EXPECT_TRUE(projector.ok()) << projector.status();
  return projector.ok() ? std::move(*projector) : nullptr;
}

LidarDepthOptions NoInflation() {
  LidarDepthOptions options;
  options.inflation_gain_px_m = 0.0;
  options.min_radius_px = 0;
  options.max_radius_px = 0;
  return options;
}

// A vertical wall x = wall_x_m in the vehicle frame, sampled like a lidar: fixed angular steps.
PointCloud WallScan(double wall_x_m, double azimuth_step_deg, double elevation_step_deg) {
  PointCloud cloud;
  cloud.frame = "base_link";
  const double lidar_height_m = 1.2;
  for (double azimuth = -60.0; azimuth <= 60.0; azimuth += azimuth_step_deg) {
    for (double elevation = -30.0; elevation <= 30.0; elevation += elevation_step_deg) {
      const double a = azimuth * M_PI / 180.0;
      const double e = elevation * M_PI / 180.0;
      const double range = wall_x_m / (std::cos(a) * std::cos(e));
      cloud.points.push_back(CloudPoint{static_cast<float>(wall_x_m),
                                        static_cast<float>(range * std::cos(e) * std::sin(a)),
                                        static_cast<float>(lidar_height_m + range * std::sin(e)), 1.0f});
    }
  }
  return cloud;
}

double CoveredFraction(const cv::Mat& depth_m) {
  return static_cast<double>(cv::countNonZero(depth_m > 0.0f)) / static_cast<double>(depth_m.total());
}

TEST(LidarDepthProjectorTest, AFlatWallAtKnownDepthProjectsToThatDepth) {
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(LidarDepthOptions());
  ASSERT_NE(projector, nullptr);
  absl::StatusOr<DepthImage> image = projector->Project(WallScan(5.3, 0.2, 0.2));
  ASSERT_TRUE(image.ok()) << image.status();
  ASSERT_EQ(image->depth_m.type(), CV_32FC1);
  ASSERT_EQ(image->depth_m.rows, 480);
  ASSERT_EQ(image->depth_m.cols, 640);
  // The camera is 0.3 m ahead of the vehicle origin: the wall is 5.0 m in front of it, at every pixel.
  double min_depth = 0.0;
  double max_depth = 0.0;
  cv::minMaxLoc(image->depth_m, &min_depth, &max_depth, nullptr, nullptr, image->depth_m > 0.0f);
  EXPECT_NEAR(min_depth, 5.0, 1e-4);
  EXPECT_NEAR(max_depth, 5.0, 1e-4);
  // A 120 x 60 degree scan covers the whole 90 x 74 degree image except the top and bottom rows.
  EXPECT_GT(CoveredFraction(image->depth_m(cv::Rect(0, 60, 640, 360))), 0.99);
  EXPECT_GT(image->points_used, 0);
  EXPECT_GT(image->points_ignored, 0);  // the parts of the scan outside the field of view
}

TEST(LidarDepthProjectorTest, TheNearestReturnWinsWhateverTheOrder) {
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(NoInflation(), Rigid3::Identity());
  ASSERT_NE(projector, nullptr);
  // Camera frame = cloud frame here: two returns on the optical axis ray through pixel (320, 240).
  const auto on_ray = [](float z) { return CloudPoint{0.5f * z / 320.0f, 0.5f * z / 320.0f, z, 1.0f}; };
  for (const bool near_first : {true, false}) {
    PointCloud cloud;
    cloud.points = near_first ? std::vector<CloudPoint>{on_ray(3.0f), on_ray(6.0f)}
                              : std::vector<CloudPoint>{on_ray(6.0f), on_ray(3.0f)};
    absl::StatusOr<DepthImage> image = projector->Project(cloud);
    ASSERT_TRUE(image.ok()) << image.status();
    EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 320), 3.0f);
    EXPECT_EQ(cv::countNonZero(image->depth_m), 1);
  }
}

TEST(LidarDepthProjectorTest, ANearSquareCoversAFarReturnButAFarSquareDoesNotCoverANearReturn) {
  LidarDepthOptions options;
  options.inflation_gain_px_m = 6.0;
  options.max_radius_px = 10;
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(options, Rigid3::Identity());
  ASSERT_NE(projector, nullptr);
  PointCloud cloud;
  // Near return at 1 m (radius 6) at pixel (320, 240): columns 314..326. Far return at 2 m (radius 3) at
  // pixel (325, 240): columns 322..328.
  cloud.points.push_back(CloudPoint{0.5f / 320.0f, 0.5f / 320.0f, 1.0f, 1.0f});
  cloud.points.push_back(CloudPoint{5.5f * 2.0f / 320.0f, 0.5f * 2.0f / 320.0f, 2.0f, 1.0f});
  absl::StatusOr<DepthImage> image = projector->Project(cloud);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 325), 1.0f);  // the far return's own pixel: near wins
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 326), 1.0f);  // edge of the near square
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 327), 2.0f);  // only the far square reaches here
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 328), 2.0f);
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 329), 0.0f);
  EXPECT_FLOAT_EQ(image->depth_m.at<float>(240, 313), 0.0f);
}

// The same two returns and a third far one beyond the near square: each return is listed once, at its own
// pixel, unless a nearer return's square covers that pixel.
TEST(LidarDepthProjectorTest, VisibleReturnsAreTheReturnsNoNearerSquareHides) {
  LidarDepthOptions options;
  options.inflation_gain_px_m = 6.0;
  options.max_radius_px = 10;
  options.list_visible_returns = true;
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(options, Rigid3::Identity());
  ASSERT_NE(projector, nullptr);
  PointCloud cloud;
  cloud.points.push_back(CloudPoint{0.5f / 320.0f, 0.5f / 320.0f, 1.0f, 1.0f});                // (320, 240)
  cloud.points.push_back(CloudPoint{5.5f * 2.0f / 320.0f, 0.5f * 2.0f / 320.0f, 2.0f, 1.0f});  // (325, 240)
  cloud.points.push_back(CloudPoint{10.5f * 2.0f / 320.0f, 0.5f * 2.0f / 320.0f, 2.0f, 1.0f}); // (330, 240)
  absl::StatusOr<DepthImage> image = projector->Project(cloud);
  ASSERT_TRUE(image.ok()) << image.status();
  ASSERT_EQ(image->visible_returns.size(), 2u);
  EXPECT_EQ(image->visible_returns[0].column_px, 320);
  EXPECT_EQ(image->visible_returns[0].row_px, 240);
  EXPECT_FLOAT_EQ(image->visible_returns[0].point_camera_m.z(), 1.0f);
  EXPECT_EQ(image->visible_returns[1].column_px, 330);
  EXPECT_FLOAT_EQ(image->visible_returns[1].point_camera_m.x(), 10.5f * 2.0f / 320.0f);
  // The image still has many pixels per return.
  EXPECT_GT(cv::countNonZero(image->depth_m > 0.0f), 100);
  // Not listed unless asked for.
  options.list_visible_returns = false;
  const absl::StatusOr<DepthImage> unlisted = MakeProjector(options, Rigid3::Identity())->Project(cloud);
  ASSERT_TRUE(unlisted.ok()) << unlisted.status();
  EXPECT_TRUE(unlisted->visible_returns.empty());
}

TEST(LidarDepthProjectorTest, AReturnCoversASquareWhoseRadiusShrinksWithDepth) {
  LidarDepthOptions options;
  options.inflation_gain_px_m = 6.0;
  options.min_radius_px = 1;
  options.max_radius_px = 4;
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(options, Rigid3::Identity());
  ASSERT_NE(projector, nullptr);
  // radius = clamp(round(6 / z), 1, 4): z = 1 -> 4 (clamped from 6), 2 -> 3, 4 -> 2 (1.5 rounds up), 20 -> 1.
  for (const auto& [z, radius] : std::vector<std::pair<float, int>>{{1.0f, 4}, {2.0f, 3}, {4.0f, 2}, {20.0f, 1}}) {
    PointCloud cloud;
    cloud.points.push_back(CloudPoint{0.5f * z / 320.0f, 0.5f * z / 320.0f, z, 1.0f});
    absl::StatusOr<DepthImage> image = projector->Project(cloud);
    ASSERT_TRUE(image.ok()) << image.status();
    EXPECT_EQ(cv::countNonZero(image->depth_m), (2 * radius + 1) * (2 * radius + 1)) << "z " << z;
  }
}

TEST(LidarDepthProjectorTest, InflationMakesTheImageDenserAtShortRange) {
  LidarDepthOptions options;
  options.inflation_gain_px_m = 12.0;
  options.max_radius_px = 6;
  std::unique_ptr<LidarDepthProjector> inflated = MakeProjector(options);
  std::unique_ptr<LidarDepthProjector> plain = MakeProjector(NoInflation());
  ASSERT_NE(inflated, nullptr);
  ASSERT_NE(plain, nullptr);
  // A sparse scan: 1.5 degrees between rings (about 8-10 px here), 0.4 degrees between columns. At 1.8 m the
  // radius is 6 px (13 px squares, gaps closed); at 12.3 m it is 1 px.
  const cv::Rect centre(100, 100, 440, 280);
  const auto covered = [&](const LidarDepthProjector& projector, double wall_x_m) {
    absl::StatusOr<DepthImage> image = projector.Project(WallScan(wall_x_m, 0.4, 1.5));
    EXPECT_TRUE(image.ok()) << image.status();
    return image.ok() ? CoveredFraction(image->depth_m(centre)) : 0.0;
  };
  const double near_inflated = covered(*inflated, 1.8);
  const double far_inflated = covered(*inflated, 12.3);
  const double near_plain = covered(*plain, 1.8);
  EXPECT_GT(near_inflated, 0.95);
  EXPECT_GT(near_inflated, far_inflated + 0.3);
  EXPECT_LT(near_plain, 0.3);
}

TEST(LidarDepthProjectorTest, IgnoresReturnsBehindTheCameraOffTheImageOrNotFinite) {
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(NoInflation(), Rigid3::Identity());
  ASSERT_NE(projector, nullptr);
  PointCloud cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud.points = {{0.0f, 0.0f, -2.0f, 1.0f},
                  {100.0f, 0.0f, 1.0f, 1.0f},
                  {nan, 0.0f, 2.0f, 1.0f},
                  {0.0f, 0.0f, nan, 1.0f},
                  {0.0f, 0.0f, 2.0f, 1.0f}};
  absl::StatusOr<DepthImage> image = projector->Project(cloud);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->points_used, 1);
  EXPECT_EQ(image->points_ignored, 4);
  EXPECT_EQ(cv::countNonZero(image->depth_m), 1);
}

TEST(LidarDepthProjectorTest, RejectsAnEmptyCloudOrACloudInTheWrongFrame) {
  LidarDepthOptions options;
  options.expected_cloud_frame = "base_link";
  std::unique_ptr<LidarDepthProjector> projector = MakeProjector(options);
  ASSERT_NE(projector, nullptr);
  absl::StatusOr<DepthImage> empty = projector->Project(PointCloud{});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(empty.status().message().find("empty"), std::string::npos);
  PointCloud wrong_frame = WallScan(5.0, 1.0, 1.0);
  wrong_frame.frame = "map";
  absl::StatusOr<DepthImage> wrong = projector->Project(wrong_frame);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("'map'"), std::string::npos) << wrong.status();
}

TEST(LidarDepthProjectorTest, RejectsBadIntrinsicsExtrinsicsAndOptions) {
  const auto code = [](const PinholeIntrinsics& intrinsics, const Rigid3& extrinsics,
                       const LidarDepthOptions& options) {
    return LidarDepthProjector::Create(intrinsics, extrinsics, options).status().code();
  };
  const LidarDepthOptions options;
  const Rigid3 identity = Rigid3::Identity();
  PinholeIntrinsics intrinsics;
  intrinsics.fx_px = 0.0;
  EXPECT_EQ(code(intrinsics, identity, options), absl::StatusCode::kInvalidArgument);
  intrinsics = PinholeIntrinsics();
  intrinsics.width_px = 0;
  EXPECT_EQ(code(intrinsics, identity, options), absl::StatusCode::kInvalidArgument);
  intrinsics = PinholeIntrinsics();
  intrinsics.cy_px = std::nan("");
  EXPECT_EQ(code(intrinsics, identity, options), absl::StatusCode::kInvalidArgument);

  Rigid3 scaled = Rigid3::Identity();
  scaled.linear() *= 2.0;
  EXPECT_EQ(code(PinholeIntrinsics(), scaled, options), absl::StatusCode::kInvalidArgument);

  LidarDepthOptions bad = options;
  bad.max_radius_px = -1;
  EXPECT_EQ(code(PinholeIntrinsics(), identity, bad), absl::StatusCode::kInvalidArgument);
  bad = options;
  bad.min_depth_m = 0.0;
  EXPECT_EQ(code(PinholeIntrinsics(), identity, bad), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code(PinholeIntrinsics(), identity, options), absl::StatusCode::kOk);
}

}  // namespace
}  // namespace rackscan::depth
