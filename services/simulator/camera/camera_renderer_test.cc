#include "services/simulator/camera/camera_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include <opencv2/imgproc.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/simulator/camera/aisle_test_scene.h"

namespace rackscan::sim {
namespace {

constexpr double kFovDeg = 90.0;
constexpr double kCameraHeightM = 1.0;
constexpr float kPixelTolerance = 1.0f;  // visible-pixel boxes are quantised to whole pixels

ScenePrimitive MakeBox(int32_t id, const Eigen::Vector3d& center, const Eigen::Vector3d& size, double yaw = 0.0) {
  ScenePrimitive p;
  p.cuboid.center_m = center;
  p.cuboid.size_m = size;
  p.cuboid.yaw_rad = yaw;
  p.material = Material::kCardboard;
  p.kind = PrimitiveKind::kBox;
  p.object_id = id;
  p.base_color = Eigen::Vector3f(0.42f, 0.25f, 0.11f);
  p.appearance_seed = static_cast<uint32_t>(1000 + id);
  return p;
}

// A camera at (0, 0, 1 m) looking along world +x.
PinholeCamera ForwardCamera() {
  return PinholeCamera::FromHorizontalFov(640, 480, kFovDeg, CameraPoseLookingAlong(0.0, 0.0, kCameraHeightM, 0.0));
}

Scene SceneWithFloor() {
  Scene scene;
  scene.floor_min_m = Eigen::Vector2d(-20.0, -20.0);
  scene.floor_max_m = Eigen::Vector2d(20.0, 20.0);
  return scene;
}

std::optional<VisibleBox> FindBox(const RenderedImage& image, int32_t id) {
  for (const VisibleBox& box : image.boxes) {
    if (box.box_id == id) return box;
  }
  return std::nullopt;
}

RenderOptions NoiselessOptions() {
  RenderOptions options;
  options.read_noise_sigma_dn = 0.0;
  options.shot_noise_gain = 0.0;
  options.exposure_min = 1.0;
  options.exposure_max = 1.0;
  return options;
}

TEST(CameraRendererTest, ProjectedCuboidCornersMatchTheTwoDBoxOfAnUnoccludedBox) {
  Scene scene = SceneWithFloor();
  const ScenePrimitive box = MakeBox(7, Eigen::Vector3d(5.0, 0.4, 1.1), Eigen::Vector3d(0.6, 0.5, 0.4), 0.35);
  scene.primitives.push_back(box);
  const PinholeCamera camera = ForwardCamera();
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> image = renderer.Render(scene, camera, 1);
  ASSERT_TRUE(image.ok()) << image.status();

  float u_min = std::numeric_limits<float>::max(), v_min = u_min, u_max = -u_min, v_max = -u_min;
  const Rigid3 camera_from_world = camera.world_from_camera.inverse();
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(box.cuboid.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d sign((corner & 1) ? 0.5 : -0.5, (corner & 2) ? 0.5 : -0.5, (corner & 4) ? 0.5 : -0.5);
    const Eigen::Vector3d world = box.cuboid.center_m + rotation * box.cuboid.size_m.cwiseProduct(sign);
    const Eigen::Vector2d pixel = camera.Project(camera_from_world * world);
    u_min = std::min(u_min, static_cast<float>(pixel.x()));
    u_max = std::max(u_max, static_cast<float>(pixel.x()));
    v_min = std::min(v_min, static_cast<float>(pixel.y()));
    v_max = std::max(v_max, static_cast<float>(pixel.y()));
  }
  const std::optional<VisibleBox> seen = FindBox(*image, 7);
  ASSERT_TRUE(seen.has_value());
  EXPECT_NEAR(seen->x_min, u_min, kPixelTolerance);
  EXPECT_NEAR(seen->x_max, u_max, kPixelTolerance);
  EXPECT_NEAR(seen->y_min, v_min, kPixelTolerance);
  EXPECT_NEAR(seen->y_max, v_max, kPixelTolerance);
  EXPECT_DOUBLE_EQ(seen->visible_fraction, 1.0);
  EXPECT_EQ(seen->visible_pixels, seen->unoccluded_pixels);
  EXPECT_GT(seen->visible_pixels, 1000);
}

TEST(CameraRendererTest, ABoxBehindAnotherIsPartlyVisibleAndTheOccluderFullyVisible) {
  Scene scene = SceneWithFloor();
  scene.primitives.push_back(MakeBox(1, Eigen::Vector3d(3.0, 0.0, 1.0), Eigen::Vector3d(0.4, 0.4, 0.4)));  // occluder
  scene.primitives.push_back(MakeBox(2, Eigen::Vector3d(6.0, 0.3, 1.0), Eigen::Vector3d(0.6, 0.8, 0.6)));  // behind
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> image = renderer.Render(scene, ForwardCamera(), 3);
  ASSERT_TRUE(image.ok()) << image.status();
  const std::optional<VisibleBox> front = FindBox(*image, 1);
  const std::optional<VisibleBox> back = FindBox(*image, 2);
  ASSERT_TRUE(front.has_value());
  ASSERT_TRUE(back.has_value());
  EXPECT_NEAR(front->visible_fraction, 1.0, 1e-9);
  EXPECT_LT(back->visible_fraction, 0.9);
  EXPECT_GT(back->visible_fraction, 0.1);
  EXPECT_LT(back->visible_pixels, back->unoccluded_pixels);
}

TEST(CameraRendererTest, AFullyHiddenBoxIsNotListed) {
  Scene scene = SceneWithFloor();
  scene.primitives.push_back(MakeBox(1, Eigen::Vector3d(2.0, 0.0, 1.0), Eigen::Vector3d(0.4, 2.0, 2.0)));
  scene.primitives.push_back(MakeBox(2, Eigen::Vector3d(6.0, 0.0, 1.0), Eigen::Vector3d(0.3, 0.3, 0.3)));
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> image = renderer.Render(scene, ForwardCamera(), 3);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_TRUE(FindBox(*image, 1).has_value());
  EXPECT_FALSE(FindBox(*image, 2).has_value());
}

TEST(CameraRendererTest, ABoxCutByTheImageBorderCountsOnlyPixelsInsideTheImage) {
  Scene scene = SceneWithFloor();
  // Straddles the left image border (the camera looks along +x, so +y is to the left).
  scene.primitives.push_back(MakeBox(4, Eigen::Vector3d(3.0, 3.0, 1.0), Eigen::Vector3d(1.0, 1.0, 0.5)));
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> image = renderer.Render(scene, ForwardCamera(), 3);
  ASSERT_TRUE(image.ok()) << image.status();
  const std::optional<VisibleBox> box = FindBox(*image, 4);
  ASSERT_TRUE(box.has_value());
  EXPECT_FLOAT_EQ(box->x_min, -0.5f);
  EXPECT_GT(box->x_max, 10.0f);
  EXPECT_NEAR(box->visible_fraction, 1.0, 1e-9);
}

TEST(CameraRendererTest, ABoxBehindTheCameraHasNoTwoDBox) {
  Scene scene = SceneWithFloor();
  scene.primitives.push_back(MakeBox(5, Eigen::Vector3d(-3.0, 0.0, 1.0), Eigen::Vector3d(0.5, 0.5, 0.5)));
  // And one crossing the camera plane, beside the camera: only its part in front may be listed.
  scene.primitives.push_back(MakeBox(6, Eigen::Vector3d(0.0, -1.0, 1.0), Eigen::Vector3d(2.0, 0.4, 0.4)));
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> image = renderer.Render(scene, ForwardCamera(), 3);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_FALSE(FindBox(*image, 5).has_value());
  const std::optional<VisibleBox> crossing = FindBox(*image, 6);
  ASSERT_TRUE(crossing.has_value());
  EXPECT_GE(crossing->x_min, -0.5f);
  EXPECT_LE(crossing->x_max, 639.5f);
  EXPECT_GT(crossing->x_min, 320.0f);  // it is on the right (-y)
}

TEST(CameraRendererTest, TheSameSeedGivesTheSameImageAndAnotherSeedOtherNoise) {
  AisleSceneOptions scene_options;
  scene_options.seed = 11;
  const Scene scene = MakeAisleScene(scene_options);
  const PinholeCamera camera =
      PinholeCamera::FromHorizontalFov(320, 240, kFovDeg, CameraPoseLookingAlong(-2.0, 0.0, 1.3, 0.0));
  const CameraRenderer renderer{RenderOptions{}};
  const absl::StatusOr<RenderedImage> a = renderer.Render(scene, camera, 42);
  const absl::StatusOr<RenderedImage> b = renderer.Render(scene, camera, 42);
  const absl::StatusOr<RenderedImage> c = renderer.Render(scene, camera, 43);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(cv::norm(a->bgr, b->bgr, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a->bgr, c->bgr, cv::NORM_L1), 0.0);
  ASSERT_EQ(a->boxes.size(), b->boxes.size());
  ASSERT_EQ(a->boxes.size(), c->boxes.size());  // ground truth does not depend on the frame seed
  for (size_t i = 0; i < a->boxes.size(); ++i) {
    EXPECT_EQ(a->boxes[i].box_id, c->boxes[i].box_id);
    EXPECT_EQ(a->boxes[i].visible_pixels, c->boxes[i].visible_pixels);
  }
}

TEST(CameraRendererTest, ExposureChangesFromFrameToFrameWithinTheConfiguredRange) {
  Scene scene = SceneWithFloor();
  RenderOptions options;
  options.exposure_min = 0.5;
  options.exposure_max = 2.0;
  const CameraRenderer renderer(options);
  double lowest = 10.0, highest = 0.0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const absl::StatusOr<RenderedImage> image = renderer.Render(scene, ForwardCamera(), seed);
    ASSERT_TRUE(image.ok());
    lowest = std::min(lowest, image->exposure);
    highest = std::max(highest, image->exposure);
  }
  EXPECT_GE(lowest, 0.5);
  EXPECT_LE(highest, 2.0);
  EXPECT_GT(highest / lowest, 1.5);
}

TEST(CameraRendererTest, ABadCameraIsInvalidArgument) {
  const Scene scene = SceneWithFloor();
  const CameraRenderer renderer{RenderOptions{}};
  PinholeCamera camera = ForwardCamera();
  camera.width = 0;
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
  camera = ForwardCamera();
  camera.height = -4;
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
  camera = ForwardCamera();
  camera.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
  camera = ForwardCamera();
  camera.fy = -300.0;
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
  camera = ForwardCamera();
  camera.cx = std::numeric_limits<double>::infinity();
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
  camera = ForwardCamera();
  camera.world_from_camera.linear() *= 2.0;  // not a rigid transform
  EXPECT_EQ(renderer.Render(scene, camera, 1).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CameraRendererTest, ANonFiniteOrNegativePrimitiveIsInvalidArgument) {
  Scene scene = SceneWithFloor();
  scene.primitives.push_back(MakeBox(1, Eigen::Vector3d(3.0, 0.0, 1.0), Eigen::Vector3d(0.4, -0.4, 0.4)));
  const CameraRenderer renderer{RenderOptions{}};
  const absl::Status status = renderer.Render(scene, ForwardCamera(), 1).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), testing::HasSubstr("primitive 0"));
  scene.primitives[0].cuboid.size_m.y() = 0.4;
  scene.primitives[0].cuboid.yaw_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(renderer.Render(scene, ForwardCamera(), 1).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CameraRendererTest, BadOptionsAreInvalidArgument) {
  RenderOptions options;
  options.near_plane_m = 0.0;
  EXPECT_EQ(CameraRenderer(options).Render(SceneWithFloor(), ForwardCamera(), 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = RenderOptions{};
  options.exposure_min = 2.0;
  options.exposure_max = 1.0;
  EXPECT_EQ(CameraRenderer(options).Render(SceneWithFloor(), ForwardCamera(), 1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(CameraRendererTest, DepthAndObjectIdImagesMatchTheGeometry) {
  Scene scene = SceneWithFloor();
  // A box whose -x face is at x = 4 m, straight ahead of the camera (camera at x = 0).
  scene.primitives.push_back(MakeBox(9, Eigen::Vector3d(4.5, 0.0, 1.0), Eigen::Vector3d(1.0, 1.0, 1.0)));
  RenderOptions options;
  options.output_depth = true;
  options.output_object_ids = true;
  const absl::StatusOr<RenderedImage> image = CameraRenderer(options).Render(scene, ForwardCamera(), 1);
  ASSERT_TRUE(image.ok());
  ASSERT_EQ(image->depth_m.type(), CV_32FC1);
  EXPECT_NEAR(image->depth_m.at<float>(240, 320), 4.0f, 1e-3f);
  EXPECT_EQ(image->object_ids.at<int32_t>(240, 320), 9);
  // The bottom row sees the floor 1 m below: z = fy * h / (v - cy).
  const PinholeCamera camera = ForwardCamera();
  const double floor_z = camera.fy * kCameraHeightM / (479 - camera.cy);
  EXPECT_NEAR(image->depth_m.at<float>(479, 5), floor_z, 1e-3 * floor_z);
  EXPECT_EQ(image->object_ids.at<int32_t>(479, 5), -1);
}

TEST(CameraRendererTest, TheAisleSceneLooksLikeLitCardboardRacksAndAFloorLine) {
  AisleSceneOptions scene_options;
  scene_options.seed = 3;
  const Scene scene = MakeAisleScene(scene_options);
  const absl::StatusOr<RenderedImage> image = CameraRenderer(NoiselessOptions())
      .Render(scene, PinholeCamera::FromHorizontalFov(640, 480, kFovDeg, CameraPoseLookingAlong(-2.5, -0.3, 1.3, 0.0)), 1);
  ASSERT_TRUE(image.ok());
  EXPECT_GT(image->boxes.size(), 50u);
  // Neither black nor blown out, with real contrast.
  cv::Scalar mean, stddev;
  cv::meanStdDev(image->bgr, mean, stddev);
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(mean[k], 50.0);
    EXPECT_LT(mean[k], 200.0);
    EXPECT_GT(stddev[k], 25.0);
  }
  // Cardboard-brown pixels (R > G > B clearly) and yellow floor-line pixels in the lower half.
  int brown = 0, yellow = 0;
  for (int v = 0; v < image->bgr.rows; ++v) {
    for (int u = 0; u < image->bgr.cols; ++u) {
      const cv::Vec3b p = image->bgr.at<cv::Vec3b>(v, u);
      const int b = p[0], g = p[1], r = p[2];
      if (r > g + 15 && g > b + 15 && r < 230) ++brown;
      if (v > 300 && r > 150 && g > 100 && b < 60) ++yellow;
    }
  }
  EXPECT_GT(brown, 20000);
  EXPECT_GT(yellow, 300);
  for (const VisibleBox& box : image->boxes) {
    EXPECT_GE(box.x_min, -0.5f);
    EXPECT_LE(box.x_max, 639.5f);
    EXPECT_LT(box.x_min, box.x_max);
    EXPECT_GT(box.visible_fraction, 0.0);
    EXPECT_LE(box.visible_fraction, 1.0);
  }
}

TEST(CameraRendererTest, TheFloorUnderAShelfIsDarkerThanTheOpenFloor) {
  // A shelf board 1.5 m up covering the floor at y > 0 (left of the camera), the camera looking down at it.
  Scene scene = SceneWithFloor();
  ScenePrimitive shelf;
  shelf.cuboid.center_m = Eigen::Vector3d(4.0, 2.0, 1.5);
  shelf.cuboid.size_m = Eigen::Vector3d(8.0, 4.0, 0.05);
  shelf.material = Material::kRackBeam;
  scene.primitives.push_back(shelf);
  const PinholeCamera camera =
      PinholeCamera::FromHorizontalFov(320, 240, kFovDeg, CameraPoseLookingAlong(0.0, 0.0, 1.0, 0.0, 0.5));
  RenderOptions options = NoiselessOptions();
  options.vignetting = 0.0;
  options.ceiling_lights = false;  // uniform light, so only the cover makes a difference
  options.output_object_ids = true;
  const absl::StatusOr<RenderedImage> image = CameraRenderer(options).Render(scene, camera, 1);
  ASSERT_TRUE(image.ok());
  // Floor pixels in the bottom rows, left (under the shelf) and right (open), same distance.
  const cv::Vec3b covered = image->bgr.at<cv::Vec3b>(230, 60);
  const cv::Vec3b open = image->bgr.at<cv::Vec3b>(230, 260);
  EXPECT_LT(covered[1] + 20, open[1]);
  options.overhead_shadowing = 0.0f;
  const absl::StatusOr<RenderedImage> unshaded = CameraRenderer(options).Render(scene, camera, 1);
  ASSERT_TRUE(unshaded.ok());
  EXPECT_NEAR(unshaded->bgr.at<cv::Vec3b>(230, 60)[1], unshaded->bgr.at<cv::Vec3b>(230, 260)[1], 8);
}

TEST(CameraRendererTest, MotionBlurSmearsTheImageButNotTheGroundTruth) {
  AisleSceneOptions scene_options;
  const Scene scene = MakeAisleScene(scene_options);
  const PinholeCamera camera =
      PinholeCamera::FromHorizontalFov(320, 240, kFovDeg, CameraPoseLookingAlong(-2.0, 0.0, 1.3, 0.0));
  RenderOptions sharp = NoiselessOptions();
  RenderOptions blurred = sharp;
  blurred.motion_blur = true;
  blurred.motion_blur_length_px = 9.0;
  const absl::StatusOr<RenderedImage> a = CameraRenderer(sharp).Render(scene, camera, 1);
  const absl::StatusOr<RenderedImage> b = CameraRenderer(blurred).Render(scene, camera, 1);
  ASSERT_TRUE(a.ok() && b.ok());
  // Horizontal gradients shrink under a horizontal blur.
  cv::Mat gray_a, gray_b, grad_a, grad_b;
  cv::cvtColor(a->bgr, gray_a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b->bgr, gray_b, cv::COLOR_BGR2GRAY);
  cv::Sobel(gray_a, grad_a, CV_32F, 1, 0);
  cv::Sobel(gray_b, grad_b, CV_32F, 1, 0);
  EXPECT_LT(cv::norm(grad_b, cv::NORM_L1), 0.7 * cv::norm(grad_a, cv::NORM_L1));
  ASSERT_EQ(a->boxes.size(), b->boxes.size());
}

}  // namespace
}  // namespace rackscan::sim
