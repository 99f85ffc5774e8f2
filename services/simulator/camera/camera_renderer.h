#ifndef RACKSCAN_SERVICES_SIMULATOR_CAMERA_CAMERA_RENDERER_H_
#define RACKSCAN_SERVICES_SIMULATOR_CAMERA_CAMERA_RENDERER_H_

// The simulator's camera: a CPU z-buffer rasterizer that turns a Scene (services/simulator/scene.h) into a
// BGR image of a warehouse aisle plus per-frame ground truth (each visible box's 2D box and visible
// fraction). No OpenGL, no gRPC. See README.md beside this file for the pipeline and measured speed.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/simulator/scene.h"

namespace rackscan::sim {

// A pinhole camera without distortion. Pixel coordinates follow OpenCV: u to the right, v down, and the
// centre of pixel (i, j) is at (u, v) = (i, j), so the image spans [-0.5, width - 0.5] x [-0.5, height - 0.5].
// A camera-frame point (x, y, z), z > 0, projects to u = fx * x / z + cx, v = fy * y / z + cy.
struct PinholeCamera {
  int width = 640;   // pixels
  int height = 480;  // pixels
  double fx = 320.0;  // pixels (default: 90 degrees horizontal field of view at 640 px)
  double fy = 320.0;  // pixels
  double cx = 319.5;  // pixels
  double cy = 239.5;  // pixels
  // Maps camera-frame points to the world. Camera frame is OpenCV's: x right, y down, z forward (optical axis).
  Rigid3 world_from_camera = Rigid3::Identity();

  // Square pixels, principal point at the image centre ((width - 1) / 2, (height - 1) / 2), and
  // fx = fy = (width / 2) / tan(horizontal_fov / 2). Does not validate; Render() does.
  static PinholeCamera FromHorizontalFov(int width, int height, double horizontal_fov_deg,
                                         const Rigid3& world_from_camera);

  // Projects a camera-frame point; only meaningful for z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_camera) const {
    return Eigen::Vector2d(fx * point_in_camera.x() / point_in_camera.z() + cx,
                           fy * point_in_camera.y() / point_in_camera.z() + cy);
  }
};

// The rotation body_from_optical between a body frame (x forward, y left, z up, as the vehicle frame) and the
// OpenCV optical frame (x right, y down, z forward). world_from_camera = world_from_body * Rigid3(this).
Eigen::Matrix3d BodyFromOpticalRotation();

// world_from_camera for a camera whose optical axis is the body frame's +x, e.g.
// WorldFromCameraOnBody(world_from_vehicle * vehicle_from_camera_body) with vehicle_from_camera_body giving
// the mounting position and any pitch.
Rigid3 WorldFromCameraOnBody(const Rigid3& world_from_body);

// Ground truth for one visible box (ScenePrimitive with kind kBox) in one frame.
struct VisibleBox {
  int32_t box_id = -1;  // ScenePrimitive::object_id
  // The tight box around the box's VISIBLE pixels (after occlusion and image clipping), in the continuous
  // pixel coordinates of PinholeCamera: x_min = (leftmost visible pixel column) - 0.5, x_max = (rightmost) + 0.5,
  // likewise for y. So x_max - x_min is the width in pixels.
  float x_min = 0.0f;
  float y_min = 0.0f;
  float x_max = 0.0f;
  float y_max = 0.0f;
  // visible pixels / pixels the box would cover inside the image if nothing occluded it, in (0, 1].
  double visible_fraction = 0.0;
  int32_t visible_pixels = 0;      // pixels where this box is the nearest surface
  int32_t unoccluded_pixels = 0;   // pixels its silhouette covers inside the image (the denominator above)
};

// Rendering options. All colours are linear RGB; intensities are relative radiance (1.0 is a white surface
// lit to full scale before exposure).
struct RenderOptions {
  // --- Geometry and culling ---
  double near_plane_m = 0.05;  // triangles are clipped at this camera depth (metres)
  double max_range_m = 80.0;   // primitives whose bounding sphere lies entirely beyond this distance are skipped
  // A box counts as visible (appears in RenderedImage::boxes) with at least this many visible pixels.
  int min_visible_pixels = 1;

  // --- Lighting (see README "Inner workings") ---
  Eigen::Vector3f ambient_from_above = Eigen::Vector3f(0.30f, 0.30f, 0.31f);  // hemisphere ambient, n = +z
  Eigen::Vector3f ambient_from_below = Eigen::Vector3f(0.13f, 0.125f, 0.12f);  // hemisphere ambient, n = -z
  Eigen::Vector3f key_light_direction = Eigen::Vector3f(0.35f, 0.55f, 1.0f);  // towards the light, world frame
  float key_light_intensity = 0.30f;  // directional (Lambert) light
  // Ceiling lights: point lights on a regular grid just below the ceiling, covering the floor extent.
  bool ceiling_lights = true;
  double ceiling_light_spacing_x_m = 6.0;
  double ceiling_light_spacing_y_m = 5.0;
  float ceiling_light_intensity = 30.0f;  // radiance at 1 m; falls off with distance squared
  // Ceiling height (metres). <= 0: automatic: 1.5 m above the highest non-wall primitive, at least the wall
  // tops and at least 6 m. The ceiling is drawn (dark, with light fixtures) where nothing else is hit above
  // the floor extent.
  double ceiling_height_m = 0.0;
  // Soft shadow from above: light on a surface with something (a shelf, pallet, box) above it is scaled by
  // 1 - overhead_shadowing (fully covered; partly covered in between). 0 = off.
  float overhead_shadowing = 0.55f;
  // Distance haze: radiance is blended towards haze_color by 1 - 1 / (1 + haze_per_m * distance).
  float haze_per_m = 0.006f;
  Eigen::Vector3f haze_color = Eigen::Vector3f(0.20f, 0.20f, 0.21f);

  // --- Surfaces without a primitive ---
  Eigen::Vector3f floor_color = Eigen::Vector3f(0.33f, 0.33f, 0.315f);  // concrete, linear RGB
  double floor_joint_spacing_m = 6.0;  // saw-cut expansion joints in the concrete, 0 = none
  Eigen::Vector3f background_color = Eigen::Vector3f(0.02f, 0.02f, 0.02f);  // where no surface is hit

  // --- Camera and sensor ---
  // Exposure multiplier = base_exposure * e^U, U uniform in [ln exposure_min, ln exposure_max], drawn from the
  // frame seed: frame-to-frame auto-exposure flicker. Set both to 1 for a fixed exposure.
  double base_exposure = 1.0;
  double exposure_min = 0.8;
  double exposure_max = 1.25;
  // Radial vignetting: brightness falls by this fraction at the image corners.
  double vignetting = 0.25;
  // Optical blur (lens point spread), Gaussian sigma in pixels; 0 = off. Also hides rasterizer aliasing.
  double optics_blur_sigma_px = 0.6;
  // Linear motion blur (camera moving during the exposure), applied before noise.
  bool motion_blur = false;
  double motion_blur_length_px = 7.0;  // blur streak length in pixels (>= 1)
  double motion_blur_angle_deg = 0.0;  // streak direction in the image, 0 = horizontal, 90 = vertical
  // Sensor noise in 8-bit digital numbers (DN): Gaussian read noise plus photon (shot) noise whose variance is
  // shot_noise_gain * signal_DN. Both 0 = noiseless.
  double read_noise_sigma_dn = 1.5;
  double shot_noise_gain = 0.08;

  // --- Optional outputs ---
  bool output_depth = false;       // fill RenderedImage::depth_m
  bool output_object_ids = false;  // fill RenderedImage::object_ids
};

struct RenderedImage {
  cv::Mat bgr;  // CV_8UC3, camera.height x camera.width
  // One entry per visible box, in the order of Scene::primitives.
  std::vector<VisibleBox> boxes;
  // With RenderOptions::output_depth: CV_32FC1, camera-frame z (metres) of the nearest surface, 0 where none.
  cv::Mat depth_m;
  // With RenderOptions::output_object_ids: CV_32SC1, ScenePrimitive::object_id of the nearest surface (-1 for
  // static primitives, the floor, the ceiling and background).
  cv::Mat object_ids;
  double exposure = 1.0;  // the exposure multiplier drawn for this frame
};

class CameraRenderer {
 public:
  explicit CameraRenderer(RenderOptions options);

  // Renders `scene` as seen by `camera`. Deterministic for the same scene, camera, options and frame_seed
  // (frame_seed drives sensor noise and exposure; box textures come from ScenePrimitive::appearance_seed).
  // INVALID_ARGUMENT for a bad camera (non-positive size, non-finite or non-positive focal lengths,
  // non-finite principal point or pose), bad options, or a primitive with non-finite or negative geometry.
  // Thread-safe: Render() is const and keeps no state between calls. Single-threaded inside.
  absl::StatusOr<RenderedImage> Render(const Scene& scene, const PinholeCamera& camera, uint64_t frame_seed) const;

  const RenderOptions& options() const { return options_; }

 private:
  RenderOptions options_;
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_CAMERA_CAMERA_RENDERER_H_
