// rackscan-camera-demo: renders the camera renderer's aisle test scene to a PNG, for looking at the output.
//
//   rackscan-camera-demo --out aisle.png [--view aisle|side|high] [--seed N] [--frame-seed N]
//                        [--motion-blur PX] [--boxes] [--noiseless] [--scale F]
//
// --boxes draws the ground-truth 2D boxes (green) over the image. --noiseless turns sensor noise off (smaller
// PNG files, for the documentation); --scale F resizes the written image by F (0 < F <= 1).

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "services/simulator/camera/aisle_test_scene.h"
#include "services/simulator/camera/camera_renderer.h"

namespace {

constexpr double kHorizontalFovDeg = 90.0;
constexpr double kCameraHeightM = 1.3;

int Usage() {
  std::fprintf(stderr,
               "usage: rackscan-camera-demo --out PATH.png [--view aisle|side|high] [--seed N] [--frame-seed N] "
               "[--motion-blur PX] [--boxes] [--noiseless] [--scale F]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::string view = "aisle";
  uint32_t seed = 1;
  uint64_t frame_seed = 1;
  double motion_blur_px = 0.0;
  bool draw_boxes = false;
  bool noiseless = false;
  double scale = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--out" && has_value) {
      out = argv[++i];
    } else if (arg == "--view" && has_value) {
      view = argv[++i];
    } else if (arg == "--seed" && has_value) {
      seed = static_cast<uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (arg == "--frame-seed" && has_value) {
      frame_seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--motion-blur" && has_value) {
      motion_blur_px = std::strtod(argv[++i], nullptr);
    } else if (arg == "--boxes") {
      draw_boxes = true;
    } else if (arg == "--noiseless") {
      noiseless = true;
    } else if (arg == "--scale" && has_value) {
      scale = std::strtod(argv[++i], nullptr);
      if (!(scale > 0.0 && scale <= 1.0)) return Usage();
    } else {
      return Usage();
    }
  }
  if (out.empty()) return Usage();

  rackscan::sim::AisleSceneOptions scene_options;
  scene_options.seed = seed;
  scene_options.bays_per_rack = 4;
  scene_options.levels = 4;
  scene_options.forklift = true;
  const rackscan::sim::Scene scene = rackscan::sim::MakeAisleScene(scene_options);

  rackscan::Rigid3 pose;
  if (view == "aisle") {
    pose = rackscan::sim::CameraPoseLookingAlong(-2.5, -0.3, kCameraHeightM, 0.0, 0.05);
  } else if (view == "side") {
    pose = rackscan::sim::CameraPoseLookingAlong(2.0, -0.6, kCameraHeightM, 1.0, 0.0);
  } else if (view == "high") {
    pose = rackscan::sim::CameraPoseLookingAlong(-3.0, 0.0, 4.0, 0.15, 0.35);
  } else {
    return Usage();
  }
  const auto camera = rackscan::sim::PinholeCamera::FromHorizontalFov(640, 480, kHorizontalFovDeg, pose);
  rackscan::sim::RenderOptions options;
  if (noiseless) {
    options.read_noise_sigma_dn = 0.0;
    options.shot_noise_gain = 0.0;
  }
  if (motion_blur_px >= 1.0) {
    options.motion_blur = true;
    options.motion_blur_length_px = motion_blur_px;
  }
  const rackscan::sim::CameraRenderer renderer(options);
  auto rendered = renderer.Render(scene, camera, frame_seed);
  if (!rendered.ok()) {
    std::fprintf(stderr, "render failed: %s\n", std::string(rendered.status().message()).c_str());
    return 1;
  }
  if (draw_boxes) {
    for (const auto& box : rendered->boxes) {
      cv::rectangle(rendered->bgr, cv::Point2f(box.x_min, box.y_min), cv::Point2f(box.x_max, box.y_max),
                    cv::Scalar(0, 255, 0), 1);
    }
  }
  if (scale < 1.0) cv::resize(rendered->bgr, rendered->bgr, cv::Size(), scale, scale, cv::INTER_AREA);
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 9};
  if (!cv::imwrite(out, rendered->bgr, png_params)) {
    std::fprintf(stderr, "could not write %s\n", out.c_str());
    return 1;
  }
  std::fprintf(stderr, "wrote %s: %zu primitives, %zu visible boxes, exposure %.3f\n", out.c_str(),
               scene.primitives.size(), rendered->boxes.size(), rendered->exposure);
  return 0;
}
