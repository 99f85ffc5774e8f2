#include "services/inventory_mapping/depth/depth_crop.h"

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <random>

#include "gtest/gtest.h"
#include "services/inventory_mapping/depth/lidar_depth_projector.h"

namespace rackscan::depth {
namespace {

constexpr uint32_t kSeed = 7;

cv::Mat ConstantDepth(float depth_m) { return cv::Mat(480, 640, CV_32FC1, cv::Scalar(depth_m)); }

TEST(DepthCropTest, PaddingShrinksTheBoxOnEverySide) {
  DepthCropOptions options;
  options.padding_fraction_x = 0.1;
  options.padding_fraction_y = 0.25;
  // A box of 100 x 40 px: 10 px off the left and right, 10 px off the top and bottom.
  absl::StatusOr<DepthCrop> crop = CropDepth(ConstantDepth(2.0f), ImageBoxPx{99.5, 49.5, 199.5, 89.5}, options);
  ASSERT_TRUE(crop.ok()) << crop.status();
  EXPECT_EQ(crop->roi_px, cv::Rect(110, 60, 80, 20));
  EXPECT_EQ(crop->depth_m.size(), cv::Size(80, 20));
  EXPECT_EQ(crop->valid_pixels, 80 * 20);

  options.padding_fraction_x = 0.0;
  options.padding_fraction_y = 0.0;
  crop = CropDepth(ConstantDepth(2.0f), ImageBoxPx{99.5, 49.5, 199.5, 89.5}, options);
  ASSERT_TRUE(crop.ok());
  EXPECT_EQ(crop->roi_px, cv::Rect(100, 50, 100, 40));
}

TEST(DepthCropTest, ClipsToTheImageAndGivesAnEmptyCropOutsideIt) {
  absl::StatusOr<DepthCrop> crop = CropDepth(ConstantDepth(2.0f), ImageBoxPx{600, 400, 700, 500}, DepthCropOptions());
  ASSERT_TRUE(crop.ok());
  EXPECT_EQ(crop->roi_px, cv::Rect(610, 410, 30, 70));
  crop = CropDepth(ConstantDepth(2.0f), ImageBoxPx{700, 10, 800, 100}, DepthCropOptions());
  ASSERT_TRUE(crop.ok());
  EXPECT_TRUE(crop->roi_px.empty());
  EXPECT_EQ(crop->valid_pixels, 0);
  absl::StatusOr<PointCloud> cloud = BackProjectToCamera(*crop, PinholeIntrinsics());
  ASSERT_TRUE(cloud.ok()) << cloud.status();
  EXPECT_TRUE(cloud->empty());
}

TEST(DepthCropTest, CountsOnlyPixelsWithDepth) {
  cv::Mat depth = cv::Mat::zeros(480, 640, CV_32FC1);
  depth(cv::Rect(100, 100, 10, 5)).setTo(3.0f);
  absl::StatusOr<DepthCrop> crop = CropDepth(depth, ImageBoxPx{50, 50, 250, 250}, DepthCropOptions());
  ASSERT_TRUE(crop.ok());
  EXPECT_EQ(crop->valid_pixels, 50);
}

TEST(DepthCropTest, RejectsBadBoxesImagesAndOptions) {
  const cv::Mat depth = ConstantDepth(1.0f);
  EXPECT_EQ(CropDepth(depth, ImageBoxPx{10, 10, 5, 20}, DepthCropOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CropDepth(depth, ImageBoxPx{std::nan(""), 10, 50, 20}, DepthCropOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CropDepth(cv::Mat(), ImageBoxPx{0, 0, 5, 5}, DepthCropOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CropDepth(cv::Mat(10, 10, CV_8UC1), ImageBoxPx{0, 0, 5, 5}, DepthCropOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  DepthCropOptions options;
  options.padding_fraction_x = 0.5;
  EXPECT_EQ(CropDepth(depth, ImageBoxPx{0, 0, 5, 5}, options).status().code(), absl::StatusCode::kInvalidArgument);
}

// Points placed on pixel centres project into those pixels (no inflation) and back-project to themselves.
TEST(DepthCropTest, BackProjectionRoundTripsThroughTheDepthImage) {
  const PinholeIntrinsics intrinsics;
  LidarDepthOptions options;
  options.inflation_gain_px_m = 0.0;
  options.max_radius_px = 0;
  absl::StatusOr<std::unique_ptr<LidarDepthProjector>> projector =
      LidarDepthProjector::Create(intrinsics, Rigid3::Identity(), options);
  ASSERT_TRUE(projector.ok()) << projector.status();

  std::mt19937 rng(kSeed);
  std::uniform_int_distribution<int> column(0, intrinsics.width_px - 1);
  std::uniform_int_distribution<int> row(0, intrinsics.height_px - 1);
  std::uniform_real_distribution<double> depth(0.5, 30.0);
  PointCloud cloud;
  cv::Mat used = cv::Mat::zeros(intrinsics.height_px, intrinsics.width_px, CV_8UC1);
  while (cloud.size() < 500) {
    const int i = column(rng);
    const int j = row(rng);
    if (used.at<uint8_t>(j, i)) continue;
    used.at<uint8_t>(j, i) = 1;
    const double z = depth(rng);
    cloud.points.push_back(CloudPoint{static_cast<float>((i - intrinsics.cx_px) * z / intrinsics.fx_px),
                                      static_cast<float>((j - intrinsics.cy_px) * z / intrinsics.fy_px),
                                      static_cast<float>(z), 1.0f});
  }
  absl::StatusOr<DepthImage> image = (*projector)->Project(cloud);
  ASSERT_TRUE(image.ok()) << image.status();
  DepthCropOptions no_padding;
  no_padding.padding_fraction_x = 0.0;
  no_padding.padding_fraction_y = 0.0;
  absl::StatusOr<DepthCrop> crop = CropDepth(
      image->depth_m, ImageBoxPx{-0.5, -0.5, intrinsics.width_px - 0.5, intrinsics.height_px - 0.5}, no_padding);
  ASSERT_TRUE(crop.ok()) << crop.status();
  EXPECT_EQ(crop->valid_pixels, 500);

  Rigid3 world_from_camera = Rigid3::Identity();
  world_from_camera.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.3, 1.0).normalized()).toRotationMatrix();
  world_from_camera.translation() = Eigen::Vector3d(12.0, -3.0, 1.5);
  absl::StatusOr<PointCloud> in_camera = BackProjectToCamera(*crop, intrinsics);
  absl::StatusOr<PointCloud> in_world = BackProjectToWorld(*crop, intrinsics, world_from_camera, "map");
  ASSERT_TRUE(in_camera.ok()) << in_camera.status();
  ASSERT_TRUE(in_world.ok()) << in_world.status();
  ASSERT_EQ(in_camera->size(), 500u);
  ASSERT_EQ(in_world->size(), 500u);
  EXPECT_EQ(in_camera->frame, "camera");
  EXPECT_EQ(in_world->frame, "map");

  // Match each back-projected point to the original of its pixel.
  for (size_t k = 0; k < in_camera->size(); ++k) {
    const CloudPoint& back = in_camera->points[k];
    const Eigen::Vector3d back_camera(back.x, back.y, back.z);
    const Eigen::Vector2d pixel(intrinsics.fx_px * back.x / back.z + intrinsics.cx_px,
                                intrinsics.fy_px * back.y / back.z + intrinsics.cy_px);
    bool found = false;
    for (const CloudPoint& original : cloud.points) {
      const Eigen::Vector3d original_camera(original.x, original.y, original.z);
      if ((original_camera - back_camera).norm() < 1e-4) {
        found = true;
        const CloudPoint& world = in_world->points[k];
        EXPECT_LT((Eigen::Vector3d(world.x, world.y, world.z) - world_from_camera * original_camera).norm(), 1e-4);
        break;
      }
    }
    EXPECT_TRUE(found) << "no original point for pixel (" << pixel.x() << ", " << pixel.y() << ")";
  }
}

TEST(DepthCropTest, ReturnsInCropAreTheVisibleReturnsWhosePixelLiesInTheCrop) {
  DepthCrop crop;
  crop.roi_px = cv::Rect(100, 50, 20, 10);  // columns 100..119, rows 50..59
  const std::vector<VisibleReturn> returns = {{100, 50, Eigen::Vector3f(1, 2, 3)},
                                              {119, 59, Eigen::Vector3f(4, 5, 6)},
                                              {120, 55, Eigen::Vector3f(7, 8, 9)},     // one column right of it
                                              {110, 49, Eigen::Vector3f(10, 11, 12)}};  // one row above it
  const std::vector<Eigen::Vector3f> points = ReturnsInCrop(returns, crop);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(points[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_TRUE(ReturnsInCrop(returns, DepthCrop{}).empty());
}

TEST(DepthCropTest, BackProjectionRejectsBadIntrinsicsAndCropsOutsideTheImage) {
  absl::StatusOr<DepthCrop> crop = CropDepth(ConstantDepth(2.0f), ImageBoxPx{10, 10, 50, 50}, DepthCropOptions());
  ASSERT_TRUE(crop.ok());
  PinholeIntrinsics bad;
  bad.fy_px = -1.0;
  EXPECT_EQ(BackProjectToCamera(*crop, bad).status().code(), absl::StatusCode::kInvalidArgument);
  PinholeIntrinsics small;
  small.width_px = 20;
  EXPECT_EQ(BackProjectToCamera(*crop, small).status().code(), absl::StatusCode::kInvalidArgument);
  Rigid3 not_rigid = Rigid3::Identity();
  not_rigid.linear()(0, 1) = 0.5;
  EXPECT_EQ(BackProjectToWorld(*crop, PinholeIntrinsics(), not_rigid).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::depth
