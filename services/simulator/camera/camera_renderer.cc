#include "services/simulator/camera/camera_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "services/simulator/camera/surface_textures.h"
#include "services/simulator/camera/triangle_rasterizer.h"

namespace rackscan::sim {
namespace {

constexpr int kMaxImageSidePx = 16384;
constexpr double kRotationTolerance = 1e-6;  // max |R^T R - I| entry for a rigid world_from_camera
// The floor's inverse depth is scaled by this, so a floor mark lying on (or a hair above) the floor wins.
constexpr float kFloorDepthScale = 1.0f - 1e-4f;
constexpr double kEdgeOnOffsetM = 1e-9;  // a face plane through the camera is seen edge-on
constexpr double kAutoCeilingClearanceM = 1.5;
constexpr double kMinAutoCeilingM = 6.0;
constexpr double kLightBelowCeilingM = 0.3;
constexpr float kLightSofteningM2 = 0.5f;  // added to the squared distance: a light is a fixture, not a point
constexpr float kFixtureHalfLengthM = 0.7f;
constexpr float kFixtureHalfWidthM = 0.12f;
constexpr float kFixtureRadiance = 6.0f;
constexpr float kCeilingAlbedo = 0.25f;
constexpr float kCeilingAmbientGain = 1.5f;  // the ceiling also sees light bounced up from the floor and racks
constexpr Rgb kCeilingLightTint{1.0f, 0.97f, 0.9f};  // slightly warm fixtures
constexpr Rgb kKeyLightTint{1.0f, 0.98f, 0.94f};
constexpr float kMinFootprintCosine = 0.2f;
constexpr int kLightReusePx = 4;
constexpr double kCoverCellM = 0.2;    // overhead cover grid resolution (coarser on huge floors, see below)
constexpr double kMaxCoverCells = 4e6;  // caps the cover grid at 16 MB
constexpr double kCoverReachM = 10.0;  // cover casters beyond the view range that still shade visible points
constexpr float kCoverProbeM = 0.3;    // how far in front of a vertical face its cover is sampled
// Primitives whose projection is larger than this are drawn without the occlusion test (it would cost more
// than it saves, and the projected rectangle is far outside int range for cuboids near the camera plane).
constexpr double kOcclusionTestMaxPx = 4096.0;  // the ceiling light is evaluated once per this many pixels of one face  // grazing faces: footprint capped at 5x the head-on value
// Tone curve: linear up to the knee, then a soft shoulder towards 1; LUT over [0, kToneLutMax], indexed by
// sqrt(x / kToneLutMax) so dark tones get fine steps while the table stays in L1 cache.
constexpr float kToneKnee = 0.75f;
constexpr float kToneLutMax = 4.0f;
constexpr int kToneLutSize = 4096;
constexpr int32_t kFloorFaceAppearance = -1;

// Everything the shading pass needs about one rasterized face, in the camera frame unless named _world.
struct FaceRecord {
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  float offset = 0.0f;  // normal . p = offset on the face plane (negative: the face looks at the camera)
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();  // the face corner at (u, v) = (0, 0)
  Eigen::Vector3f u_axis = Eigen::Vector3f::Zero();
  Eigen::Vector3f v_axis = Eigen::Vector3f::Zero();
  float size_u_m = 0.0f;
  float size_v_m = 0.0f;
  Eigen::Vector3f normal_world = Eigen::Vector3f::Zero();
  Rgb constant_light;  // hemisphere ambient + key light for this face's normal
  int32_t appearance = kFloorFaceAppearance;  // index into the appearances, kFloorFaceAppearance for the floor
  int32_t box_slot = -1;  // index into the box tallies for kBox primitives
  int32_t object_id = -1;
  CuboidFace face = CuboidFace::kTop;
};

struct BoxTally {
  int32_t box_id = -1;
  int64_t unoccluded_pixels = 0;
  int64_t visible_pixels = 0;
  int min_x = std::numeric_limits<int>::max();
  int min_y = std::numeric_limits<int>::max();
  int max_x = -1;
  int max_y = -1;
};

// Overhead cover for the soft "shadow from above" term: per floor cell, the highest top of any primitive over
// it. A surface point with something higher above it is under a shelf, a pallet or a box and gets less of the
// ceiling light and of the ambient light from above. Not exact shadows, but racks get dark insides.
class OverheadCover {
 public:
  OverheadCover(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double cell_m) : cell_m_(cell_m) {
    origin_x_ = static_cast<float>(lo.x());
    origin_y_ = static_cast<float>(lo.y());
    inv_cell_ = static_cast<float>(1.0 / cell_m);
    cells_x_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / cell_m)));
    cells_y_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / cell_m)));
    top_.assign(static_cast<size_t>(cells_x_) * cells_y_, -1.0f);
  }

  // Raises the cover over the cuboid's footprint (its axis-aligned bounding rectangle) to its top.
  void Add(const Cuboid& cuboid) {
    const double c = std::fabs(std::cos(cuboid.yaw_rad));
    const double s = std::fabs(std::sin(cuboid.yaw_rad));
    const double half_x = 0.5 * (c * cuboid.size_m.x() + s * cuboid.size_m.y());
    const double half_y = 0.5 * (s * cuboid.size_m.x() + c * cuboid.size_m.y());
    const int x0 = std::max(0, static_cast<int>((cuboid.center_m.x() - half_x - origin_x_) * inv_cell_));
    const int x1 = std::min(cells_x_ - 1, static_cast<int>((cuboid.center_m.x() + half_x - origin_x_) * inv_cell_));
    const int y0 = std::max(0, static_cast<int>((cuboid.center_m.y() - half_y - origin_y_) * inv_cell_));
    const int y1 = std::min(cells_y_ - 1, static_cast<int>((cuboid.center_m.y() + half_y - origin_y_) * inv_cell_));
    const float top = static_cast<float>(cuboid.center_m.z() + 0.5 * cuboid.size_m.z());
    for (int y = y0; y <= y1; ++y) {
      float* row = top_.data() + static_cast<size_t>(y) * cells_x_;
      for (int x = x0; x <= x1; ++x) row[x] = std::max(row[x], top);
    }
  }

  // 0 (open above) .. 1 (covered), bilinear over the four cells around (x, y), for a point at height z.
  float Covered(float x, float y, float z) const {
    const float gx = (x - origin_x_) * inv_cell_ - 0.5f;
    const float gy = (y - origin_y_) * inv_cell_ - 0.5f;
    const int ix = FloorToInt(gx);
    const int iy = FloorToInt(gy);
    const float tx = gx - static_cast<float>(ix);
    const float ty = gy - static_cast<float>(iy);
    if (ix < 0 || iy < 0 || ix + 1 >= cells_x_ || iy + 1 >= cells_y_) return 0.0f;  // the floor's outer rim
    const float threshold = z + kCoverClearanceM;
    const float* row0 = top_.data() + static_cast<size_t>(iy) * cells_x_ + ix;
    const float* row1 = row0 + cells_x_;
    const float c00 = row0[0] > threshold ? 1.0f : 0.0f;
    const float c10 = row0[1] > threshold ? 1.0f : 0.0f;
    const float c01 = row1[0] > threshold ? 1.0f : 0.0f;
    const float c11 = row1[1] > threshold ? 1.0f : 0.0f;
    const float top = c00 + (c10 - c00) * tx;
    const float bottom = c01 + (c11 - c01) * tx;
    return top + (bottom - top) * ty;
  }

  double cell_m() const { return cell_m_; }

 private:
  static constexpr float kCoverClearanceM = 0.05f;  // covers lower than this above the point do not count
  double cell_m_;
  float origin_x_ = 0.0f;
  float origin_y_ = 0.0f;
  float inv_cell_ = 1.0f;
  int cells_x_ = 1;
  int cells_y_ = 1;
  std::vector<float> top_;
};

// The ceiling light grid over the floor extent.
struct LightGrid {
  bool enabled = false;
  float origin_x = 0.0f;  // position of light (0, 0)
  float origin_y = 0.0f;
  float spacing_x = 1.0f;
  float spacing_y = 1.0f;
  int count_x = 0;
  int count_y = 0;
  float height = 0.0f;
  float intensity = 0.0f;
};

absl::Status ValidateCamera(const PinholeCamera& camera) {
  if (camera.width <= 0 || camera.height <= 0 || camera.width > kMaxImageSidePx || camera.height > kMaxImageSidePx) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera size %dx%d is invalid: width and height must be in 1..%d pixels", camera.width, camera.height,
        kMaxImageSidePx));
  }
  if (!std::isfinite(camera.fx) || !std::isfinite(camera.fy) || camera.fx <= 0.0 || camera.fy <= 0.0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera focal lengths fx=%g fy=%g are invalid: they must be finite and positive (pixels)", camera.fx,
        camera.fy));
  }
  if (!std::isfinite(camera.cx) || !std::isfinite(camera.cy)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("camera principal point (%g, %g) must be finite (pixels)", camera.cx, camera.cy));
  }
  if (!camera.world_from_camera.matrix().allFinite()) {
    return absl::InvalidArgumentError("camera world_from_camera has non-finite entries");
  }
  const Eigen::Matrix3d r = camera.world_from_camera.linear();
  const double orthogonality_error = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality_error > kRotationTolerance || r.determinant() < 0.0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera world_from_camera is not a rigid transform (|R^T R - I| = %g, det = %g)", orthogonality_error,
        r.determinant()));
  }
  return absl::OkStatus();
}

absl::Status ValidateOptions(const RenderOptions& o) {
  if (!(o.near_plane_m > 0.0) || !std::isfinite(o.near_plane_m)) {
    return absl::InvalidArgumentError(absl::StrFormat("near_plane_m=%g must be finite and > 0", o.near_plane_m));
  }
  if (!(o.max_range_m > o.near_plane_m)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("max_range_m=%g must be greater than near_plane_m=%g", o.max_range_m, o.near_plane_m));
  }
  if (!(o.base_exposure > 0.0) || !(o.exposure_min > 0.0) || !(o.exposure_max >= o.exposure_min) ||
      !std::isfinite(o.base_exposure) || !std::isfinite(o.exposure_max)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "exposure must be positive and finite with exposure_min <= exposure_max (base=%g min=%g max=%g)",
        o.base_exposure, o.exposure_min, o.exposure_max));
  }
  if (o.motion_blur && !(o.motion_blur_length_px >= 1.0 && o.motion_blur_length_px <= 255.0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("motion_blur_length_px=%g must be in [1, 255] pixels", o.motion_blur_length_px));
  }
  if (!std::isfinite(o.motion_blur_angle_deg)) {
    return absl::InvalidArgumentError("motion_blur_angle_deg must be finite");
  }
  if (!(o.optics_blur_sigma_px >= 0.0 && o.optics_blur_sigma_px <= 20.0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("optics_blur_sigma_px=%g must be in [0, 20] pixels", o.optics_blur_sigma_px));
  }
  if (!(o.read_noise_sigma_dn >= 0.0) || !(o.shot_noise_gain >= 0.0) || !std::isfinite(o.read_noise_sigma_dn) ||
      !std::isfinite(o.shot_noise_gain)) {
    return absl::InvalidArgumentError("read_noise_sigma_dn and shot_noise_gain must be finite and >= 0");
  }
  if (!(o.vignetting >= 0.0 && o.vignetting <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrFormat("vignetting=%g must be in [0, 1]", o.vignetting));
  }
  if (o.ceiling_lights && (!(o.ceiling_light_spacing_x_m > 0.0) || !(o.ceiling_light_spacing_y_m > 0.0) ||
                           !(o.ceiling_light_intensity >= 0.0f))) {
    return absl::InvalidArgumentError("ceiling light spacings must be > 0 and the intensity >= 0");
  }
  if (!(o.overhead_shadowing >= 0.0f && o.overhead_shadowing <= 1.0f)) {
    return absl::InvalidArgumentError(absl::StrFormat("overhead_shadowing=%g must be in [0, 1]", o.overhead_shadowing));
  }
  if (!(o.haze_per_m >= 0.0f) || !std::isfinite(o.ceiling_height_m) || !(o.floor_joint_spacing_m >= 0.0)) {
    return absl::InvalidArgumentError("haze_per_m and floor_joint_spacing_m must be >= 0, ceiling_height_m finite");
  }
  return absl::OkStatus();
}

absl::Status ValidateScene(const Scene& scene) {
  if (!scene.floor_min_m.allFinite() || !scene.floor_max_m.allFinite()) {
    return absl::InvalidArgumentError("scene floor extent is not finite");
  }
  for (size_t i = 0; i < scene.primitives.size(); ++i) {
    const Cuboid& c = scene.primitives[i].cuboid;
    if (!c.center_m.allFinite() || !c.size_m.allFinite() || !std::isfinite(c.yaw_rad) ||
        (c.size_m.array() < 0.0).any()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "scene primitive %d (object_id %d) has a non-finite or negative cuboid: centre (%g, %g, %g) size "
          "(%g, %g, %g) yaw %g",
          i, scene.primitives[i].object_id, c.center_m.x(), c.center_m.y(), c.center_m.z(), c.size_m.x(),
          c.size_m.y(), c.size_m.z(), c.yaw_rad));
    }
  }
  return absl::OkStatus();
}

Rgb ToRgb(const Eigen::Vector3f& v) { return Rgb{v.x(), v.y(), v.z()}; }

// splitmix64: seeds and per-frame random numbers.
uint64_t SplitMix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// A fixed table of standard-normal samples; each image row reads it from a random offset drawn from the frame
// seed. (Far cheaper than drawing ~1M normals per frame; rows never repeat a visible pattern.)
constexpr int kGaussianTableBits = 16;
constexpr uint32_t kGaussianTableMask = (1u << kGaussianTableBits) - 1;
const std::vector<float>& GaussianTable() {
  static const auto* const table = [] {
    auto* samples = new std::vector<float>(size_t{1} << kGaussianTableBits);
    uint64_t state = 0x5eed5eedULL;
    for (size_t i = 0; i < samples->size(); i += 2) {
      const double u1 = (static_cast<double>(SplitMix64(state) >> 11) + 1.0) * (1.0 / 9007199254740993.0);
      const double u2 = static_cast<double>(SplitMix64(state) >> 11) * (1.0 / 9007199254740992.0);
      const double radius = std::sqrt(-2.0 * std::log(u1));
      (*samples)[i] = static_cast<float>(radius * std::cos(2.0 * M_PI * u2));
      (*samples)[i + 1] = static_cast<float>(radius * std::sin(2.0 * M_PI * u2));
    }
    return samples;
  }();
  return *table;
}

// dn += sqrt(read_variance + shot_gain * dn) * gaussian, over `count` values (vectorisable: no aliasing).
void AddSensorNoise(const float* __restrict gaussian, int count, float read_variance, float shot_gain,
                    float* __restrict dn) {
  for (int k = 0; k < count; ++k) dn[k] += std::sqrt(read_variance + shot_gain * dn[k]) * gaussian[k];
}

float SrgbFromLinear(float x) {
  return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.0f / 2.4f) - 0.055f;
}

// Tone curve + sRGB encoding, as 8-bit digital numbers (not yet rounded).
const std::vector<float>& ToneLut() {
  static const auto* const lut = [] {
    auto* table = new std::vector<float>(kToneLutSize);
    for (int i = 0; i < kToneLutSize; ++i) {
      const float root = static_cast<float>(i) / (kToneLutSize - 1);
      const float x = kToneLutMax * root * root;
      const float toned =
          x < kToneKnee ? x : kToneKnee + (1.0f - kToneKnee) * (1.0f - std::exp(-(x - kToneKnee) / (1.0f - kToneKnee)));
      (*table)[i] = 255.0f * SrgbFromLinear(std::min(1.0f, toned));
    }
    return table;
  }();
  return *lut;
}

Rgb ConstantLight(const RenderOptions& o, const Eigen::Vector3f& normal_world) {
  const float up = 0.5f + 0.5f * normal_world.z();
  const Rgb ambient = Mix(ToRgb(o.ambient_from_below), ToRgb(o.ambient_from_above), up);
  const Eigen::Vector3f key = o.key_light_direction.normalized();
  const float lambert = std::max(0.0f, normal_world.dot(key));
  return ambient + kKeyLightTint * (o.key_light_intensity * lambert);
}

// Light from the ceiling fixtures: the (up to) four fixtures around the point, blended with smooth weights that
// sum to one, so the light pools vary smoothly across the floor without an all-lights loop.
float CeilingLight(const LightGrid& grid, const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
  if (!grid.enabled) return 0.0f;
  const float gx = (p.x() - grid.origin_x) / grid.spacing_x;
  const float gy = (p.y() - grid.origin_y) / grid.spacing_y;
  const int ix0 = FloorToInt(gx);
  const int iy0 = FloorToInt(gy);
  float tx = gx - static_cast<float>(ix0);
  float ty = gy - static_cast<float>(iy0);
  tx = tx * tx * (3.0f - 2.0f * tx);
  ty = ty * ty * (3.0f - 2.0f * ty);
  float total = 0.0f;
  for (int dy = 0; dy < 2; ++dy) {
    const int iy = std::clamp(iy0 + dy, 0, grid.count_y - 1);
    const float wy = dy == 0 ? 1.0f - ty : ty;
    for (int dx = 0; dx < 2; ++dx) {
      const int ix = std::clamp(ix0 + dx, 0, grid.count_x - 1);
      const float w = wy * (dx == 0 ? 1.0f - tx : tx);
      if (w <= 0.0f) continue;
      const float lx = grid.origin_x + ix * grid.spacing_x - p.x();
      const float ly = grid.origin_y + iy * grid.spacing_y - p.y();
      const float lz = grid.height - p.z();
      const float cosine_times_d = n.x() * lx + n.y() * ly + n.z() * lz;
      if (cosine_times_d <= 0.0f) continue;
      const float inv_d = 1.0f / std::sqrt(lx * lx + ly * ly + lz * lz + kLightSofteningM2);
      total += w * cosine_times_d * inv_d * inv_d * inv_d;
    }
  }
  return grid.intensity * total;
}

}  // namespace

PinholeCamera PinholeCamera::FromHorizontalFov(int width, int height, double horizontal_fov_deg,
                                               const Rigid3& world_from_camera) {
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = 0.5 * width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
  camera.fy = camera.fx;
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  camera.world_from_camera = world_from_camera;
  return camera;
}

Eigen::Matrix3d BodyFromOpticalRotation() {
  Eigen::Matrix3d r;
  // Columns: the optical x (right), y (down), z (forward) axes in the body frame (x forward, y left, z up).
  r.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  r.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);
  r.col(2) = Eigen::Vector3d(1.0, 0.0, 0.0);
  return r;
}

Rigid3 WorldFromCameraOnBody(const Rigid3& world_from_body) {
  Rigid3 body_from_optical = Rigid3::Identity();
  body_from_optical.linear() = BodyFromOpticalRotation();
  return world_from_body * body_from_optical;
}

CameraRenderer::CameraRenderer(RenderOptions options) : options_(std::move(options)) {}

absl::StatusOr<RenderedImage> CameraRenderer::Render(const Scene& scene, const PinholeCamera& camera,
                                                     uint64_t frame_seed) const {
  if (absl::Status status = ValidateCamera(camera); !status.ok()) return status;
  if (absl::Status status = ValidateOptions(options_); !status.ok()) return status;
  if (absl::Status status = ValidateScene(scene); !status.ok()) return status;
  const RenderOptions& o = options_;
  const int width = camera.width;
  const int height = camera.height;

  const Rigid3 camera_from_world = camera.world_from_camera.inverse(Eigen::Isometry);
  const Eigen::Matrix3d r_cw = camera_from_world.linear();
  const Eigen::Vector3d camera_position = camera.world_from_camera.translation();

  // Frustum side planes (through the camera centre, normals inwards) for culling bounding spheres.
  const std::array<Eigen::Vector3d, 4> frustum_normals = {
      Eigen::Vector3d(camera.fx, 0.0, camera.cx + 0.5).normalized(),
      Eigen::Vector3d(-camera.fx, 0.0, width - 0.5 - camera.cx).normalized(),
      Eigen::Vector3d(0.0, camera.fy, camera.cy + 0.5).normalized(),
      Eigen::Vector3d(0.0, -camera.fy, height - 0.5 - camera.cy).normalized(),
  };

  const bool has_floor = scene.floor_max_m.x() > scene.floor_min_m.x() && scene.floor_max_m.y() > scene.floor_min_m.y();
  double ceiling_height = o.ceiling_height_m;
  if (ceiling_height <= 0.0) {
    // Clear of everything but the walls, and at least as high as the walls so they meet it.
    double top = 0.0;
    double wall_top = 0.0;
    for (const ScenePrimitive& p : scene.primitives) {
      const double primitive_top = p.cuboid.center_m.z() + 0.5 * p.cuboid.size_m.z();
      if (p.material == Material::kWall) {
        wall_top = std::max(wall_top, primitive_top);
      } else {
        top = std::max(top, primitive_top);
      }
    }
    ceiling_height = std::max({kMinAutoCeilingM, top + kAutoCeilingClearanceM, wall_top});
  }
  LightGrid lights;
  if (o.ceiling_lights && has_floor) {
    lights.enabled = true;
    lights.spacing_x = static_cast<float>(o.ceiling_light_spacing_x_m);
    lights.spacing_y = static_cast<float>(o.ceiling_light_spacing_y_m);
    const Eigen::Vector2d extent = scene.floor_max_m - scene.floor_min_m;
    lights.count_x = std::max(1, static_cast<int>(std::floor(extent.x() / o.ceiling_light_spacing_x_m)));
    lights.count_y = std::max(1, static_cast<int>(std::floor(extent.y() / o.ceiling_light_spacing_y_m)));
    // Centre the grid on the floor.
    lights.origin_x = static_cast<float>(scene.floor_min_m.x() + 0.5 * (extent.x() - (lights.count_x - 1) * lights.spacing_x));
    lights.origin_y = static_cast<float>(scene.floor_min_m.y() + 0.5 * (extent.y() - (lights.count_y - 1) * lights.spacing_y));
    lights.height = static_cast<float>(ceiling_height - kLightBelowCeilingM);
    lights.intensity = o.ceiling_light_intensity;
  }

  // Overhead cover from everything within range but the walls and the floor marks.
  const bool use_cover = has_floor && o.overhead_shadowing > 0.0f;
  const Eigen::Vector2d floor_extent = has_floor ? Eigen::Vector2d(scene.floor_max_m - scene.floor_min_m) : Eigen::Vector2d::Ones();
  const double cover_cell_m = std::max(kCoverCellM, std::sqrt(floor_extent.prod() / kMaxCoverCells));
  OverheadCover cover(has_floor ? scene.floor_min_m : Eigen::Vector2d::Zero(),
                      has_floor ? scene.floor_max_m : Eigen::Vector2d::Ones(), cover_cell_m);
  if (use_cover) {
    const double reach = o.max_range_m + kCoverReachM;
    for (const ScenePrimitive& primitive : scene.primitives) {
      if (primitive.material == Material::kWall || primitive.material == Material::kFloorMark) continue;
      if ((primitive.cuboid.center_m.head<2>() - camera_position.head<2>()).norm() > reach) continue;
      cover.Add(primitive.cuboid);
    }
  }

  TriangleRasterizer rasterizer(width, height, camera.fx, camera.fy, camera.cx, camera.cy, o.near_plane_m);
  std::vector<FaceRecord> faces;
  faces.reserve(1024);
  std::vector<SurfaceAppearance> appearances;
  appearances.reserve(256);
  std::vector<BoxTally> boxes;

  // Adds one front-facing planar quad; returns the pixels it covers in the image.
  auto add_face = [&](const std::array<Eigen::Vector3d, 4>& corners_camera, const FaceRecord& record,
                      float depth_scale) -> int64_t {
    const int32_t face_id = static_cast<int32_t>(faces.size());
    faces.push_back(record);
    CameraPlane plane;
    plane.normal = record.normal.cast<double>();
    plane.offset = plane.normal.dot(corners_camera[0]);
    const int64_t covered = rasterizer.RasterizePolygon(corners_camera.data(), 4, plane, face_id, depth_scale);
    if (covered == 0) faces.pop_back();
    return covered;
  };

  // The floor as one large quad (clipped at the near plane and the guard band by the rasterizer).
  if (has_floor && camera_position.z() > 0.0) {
    const Eigen::Vector2d& lo = scene.floor_min_m;
    const Eigen::Vector2d& hi = scene.floor_max_m;
    const std::array<Eigen::Vector3d, 4> corners = {
        camera_from_world * Eigen::Vector3d(lo.x(), lo.y(), 0.0), camera_from_world * Eigen::Vector3d(hi.x(), lo.y(), 0.0),
        camera_from_world * Eigen::Vector3d(hi.x(), hi.y(), 0.0), camera_from_world * Eigen::Vector3d(lo.x(), hi.y(), 0.0)};
    FaceRecord floor;
    floor.normal = (r_cw * Eigen::Vector3d::UnitZ()).cast<float>();
    floor.offset = static_cast<float>(floor.normal.cast<double>().dot(corners[0]));
    floor.origin = corners[0].cast<float>();
    floor.normal_world = Eigen::Vector3f::UnitZ();
    floor.constant_light = ConstantLight(o, floor.normal_world);
    floor.appearance = kFloorFaceAppearance;
    add_face(corners, floor, kFloorDepthScale);
  }

  // Cuboids: cull by bounding sphere against the frustum and the range, then draw front to back so that
  // primitives hidden behind what is already drawn can be skipped whole (a hidden box is not listed anyway).
  struct Candidate {
    double depth_m;
    int32_t index;
  };
  std::vector<Candidate> candidates;
  candidates.reserve(scene.primitives.size());
  for (size_t index = 0; index < scene.primitives.size(); ++index) {
    const Cuboid& cuboid = scene.primitives[index].cuboid;
    const Eigen::Vector3d center = camera_from_world * cuboid.center_m;
    const double radius = 0.5 * cuboid.size_m.norm();
    if (center.z() + radius < o.near_plane_m || center.norm() - radius > o.max_range_m) continue;
    bool outside = false;
    for (const Eigen::Vector3d& normal : frustum_normals) outside |= normal.dot(center) < -radius;
    if (outside) continue;
    candidates.push_back(Candidate{center.z() - radius, static_cast<int32_t>(index)});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.depth_m < b.depth_m || (a.depth_m == b.depth_m && a.index < b.index);
  });

  for (const Candidate& candidate : candidates) {
    const size_t index = static_cast<size_t>(candidate.index);
    const ScenePrimitive& primitive = scene.primitives[index];
    const Cuboid& cuboid = primitive.cuboid;
    const Eigen::Vector3d center = camera_from_world * cuboid.center_m;
    const double c = std::cos(cuboid.yaw_rad);
    const double s = std::sin(cuboid.yaw_rad);
    const Eigen::Vector3d ex_world(c, s, 0.0);
    const Eigen::Vector3d ey_world(-s, c, 0.0);
    const Eigen::Vector3d ez_world = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d ex = r_cw * ex_world;
    const Eigen::Vector3d ey = r_cw * ey_world;
    const Eigen::Vector3d ez = r_cw * ez_world;
    const Eigen::Vector3d half = 0.5 * cuboid.size_m;

    struct FaceAxes {
      CuboidFace face;
      Eigen::Vector3d n, u, v, n_world;
      double half_n, size_u, size_v;
    };
    const std::array<FaceAxes, kCuboidFaceCount> face_axes = {{
        {CuboidFace::kPlusX, ex, ey, ez, ex_world, half.x(), cuboid.size_m.y(), cuboid.size_m.z()},
        {CuboidFace::kMinusX, -ex, -ey, ez, -ex_world, half.x(), cuboid.size_m.y(), cuboid.size_m.z()},
        {CuboidFace::kPlusY, ey, -ex, ez, ey_world, half.y(), cuboid.size_m.x(), cuboid.size_m.z()},
        {CuboidFace::kMinusY, -ey, ex, ez, -ey_world, half.y(), cuboid.size_m.x(), cuboid.size_m.z()},
        {CuboidFace::kTop, ez, ex, ey, ez_world, half.z(), cuboid.size_m.x(), cuboid.size_m.y()},
        {CuboidFace::kBottom, -ez, ex, -ey, -ez_world, half.z(), cuboid.size_m.x(), cuboid.size_m.y()},
    }};

    // Occlusion test on the projected bounding rectangle, when the cuboid is wholly in front of the near plane.
    {
      double min_z = std::numeric_limits<double>::max();
      double u_lo = min_z, v_lo = min_z, u_hi = -min_z, v_hi = -min_z;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d p = center + ((corner & 1) ? half.x() : -half.x()) * ex +
                                  ((corner & 2) ? half.y() : -half.y()) * ey + ((corner & 4) ? half.z() : -half.z()) * ez;
        min_z = std::min(min_z, p.z());
        const double u = camera.fx * p.x() / p.z() + camera.cx;
        const double v = camera.fy * p.y() / p.z() + camera.cy;
        u_lo = std::min(u_lo, u);
        u_hi = std::max(u_hi, u);
        v_lo = std::min(v_lo, v);
        v_hi = std::max(v_hi, v);
      }
      if (min_z > o.near_plane_m && u_hi - u_lo < kOcclusionTestMaxPx && v_hi - v_lo < kOcclusionTestMaxPx &&
          rasterizer.IsRectOccluded(static_cast<int>(std::floor(u_lo)), static_cast<int>(std::floor(v_lo)),
                                    static_cast<int>(std::ceil(u_hi)), static_cast<int>(std::ceil(v_hi)),
                                    static_cast<float>(1.0 / min_z))) {
        continue;
      }
    }

    int32_t appearance_index = -1;
    int32_t box_slot = -1;
    int64_t covered_total = 0;
    for (const FaceAxes& axes : face_axes) {
      const Eigen::Vector3d face_center = center + axes.half_n * axes.n;
      const double offset = axes.n.dot(face_center);
      if (offset > -kEdgeOnOffsetM) continue;  // back-facing or edge-on
      if (axes.size_u <= 0.0 || axes.size_v <= 0.0) continue;
      if (appearance_index < 0) {
        appearance_index = static_cast<int32_t>(appearances.size());
        appearances.push_back(MakeSurfaceAppearance(primitive));
        if (primitive.kind == PrimitiveKind::kBox) {
          box_slot = static_cast<int32_t>(boxes.size());
          boxes.push_back(BoxTally{});
          boxes.back().box_id = primitive.object_id;
        }
      }
      const Eigen::Vector3d origin = face_center - 0.5 * axes.size_u * axes.u - 0.5 * axes.size_v * axes.v;
      const std::array<Eigen::Vector3d, 4> corners = {origin, origin + axes.size_u * axes.u,
                                                      origin + axes.size_u * axes.u + axes.size_v * axes.v,
                                                      origin + axes.size_v * axes.v};
      FaceRecord record;
      record.normal = axes.n.cast<float>();
      record.offset = static_cast<float>(offset);
      record.origin = origin.cast<float>();
      record.u_axis = axes.u.cast<float>();
      record.v_axis = axes.v.cast<float>();
      record.size_u_m = static_cast<float>(axes.size_u);
      record.size_v_m = static_cast<float>(axes.size_v);
      record.normal_world = axes.n_world.cast<float>();
      record.constant_light = ConstantLight(o, record.normal_world);
      record.appearance = appearance_index;
      record.box_slot = box_slot;
      record.object_id = primitive.kind == PrimitiveKind::kStatic ? -1 : primitive.object_id;
      record.face = axes.face;
      covered_total += add_face(corners, record, 1.0f);
    }
    if (box_slot >= 0) boxes[box_slot].unoccluded_pixels = covered_total;
  }

  // Deferred shading: one surface evaluation per pixel, from the face that won the depth test. The hit point
  // is the exact intersection of the pixel ray with the face plane (perspective-correct by construction).
  RenderedImage result;
  cv::Mat linear(height, width, CV_32FC3);
  std::vector<float> ray_x(width);
  std::vector<float> ray_y(height);
  for (int i = 0; i < width; ++i) ray_x[i] = static_cast<float>((i - camera.cx) / camera.fx);
  for (int j = 0; j < height; ++j) ray_y[j] = static_cast<float>((j - camera.cy) / camera.fy);
  const Eigen::Matrix3f r_wc = camera.world_from_camera.linear().cast<float>();
  const Eigen::Vector3f t_wc = camera_position.cast<float>();
  const float inv_fx = static_cast<float>(1.0 / camera.fx);
  const Rgb floor_color = ToRgb(o.floor_color);
  const Rgb haze_color = ToRgb(o.haze_color);
  const Rgb background = ToRgb(o.background_color);
  const float joint_spacing = static_cast<float>(o.floor_joint_spacing_m);
  const Rgb ceiling_radiance = ToRgb(o.ambient_from_below) * (kCeilingAlbedo * kCeilingAmbientGain);
  const std::vector<int32_t>& face_ids = rasterizer.face_ids();
  const std::vector<float>& inverse_depth = rasterizer.inverse_depth();
  const Eigen::Vector2f floor_lo = scene.floor_min_m.cast<float>();
  const Eigen::Vector2f floor_hi = scene.floor_max_m.cast<float>();

  for (int j = 0; j < height; ++j) {
    float* out = linear.ptr<float>(j);
    // The ceiling light and the overhead cover vary slowly over a surface: they are evaluated every
    // kLightReusePx pixels along a row and reused while the face does not change.
    int32_t light_face = -1;
    int light_column = 0;
    float point_light = 0.0f;
    float light_scale = 1.0f;
    for (int i = 0; i < width; ++i) {
      const int32_t id = face_ids[static_cast<size_t>(j) * width + i];
      const Eigen::Vector3f ray(ray_x[i], ray_y[j], 1.0f);
      const float ray_length = ray.norm();
      Rgb radiance;
      float distance = 0.0f;
      if (id >= 0) {
        const FaceRecord& face = faces[id];
        const float n_dot_ray = face.normal.dot(ray);
        float z = n_dot_ray < 0.0f ? face.offset / n_dot_ray : 0.0f;
        if (!(z > 0.0f)) z = 1.0f / std::max(inverse_depth[static_cast<size_t>(j) * width + i], 1e-6f);
        const Eigen::Vector3f p = z * ray;
        const float cosine = std::max(kMinFootprintCosine, -n_dot_ray / ray_length);
        const float footprint = z * ray_length * inv_fx / cosine;
        const Eigen::Vector3f p_world = r_wc * p + t_wc;
        Rgb albedo;
        if (face.appearance == kFloorFaceAppearance) {
          albedo = FloorAlbedo(floor_color, p_world.x(), p_world.y(), footprint, joint_spacing);
        } else {
          const Eigen::Vector3f local = p - face.origin;
          SurfaceSample sample;
          sample.face = face.face;
          sample.u_m = std::clamp(local.dot(face.u_axis), 0.0f, face.size_u_m);
          sample.v_m = std::clamp(local.dot(face.v_axis), 0.0f, face.size_v_m);
          sample.size_u_m = face.size_u_m;
          sample.size_v_m = face.size_v_m;
          sample.footprint_m = footprint;
          albedo = CuboidAlbedo(appearances[face.appearance], sample);
        }
        if (id != light_face || i - light_column >= kLightReusePx) {
          point_light = CeilingLight(lights, p_world, face.normal_world);
          light_scale = 1.0f;
          if (use_cover) {
            // Sample the cover a little in front of vertical faces so a face is not covered by its own top.
            const float covered = cover.Covered(p_world.x() + kCoverProbeM * face.normal_world.x(),
                                                p_world.y() + kCoverProbeM * face.normal_world.y(), p_world.z());
            light_scale = 1.0f - o.overhead_shadowing * covered;
          }
          light_face = id;
          light_column = i;
        }
        const Rgb light = (face.constant_light + kCeilingLightTint * point_light) * light_scale;
        radiance = albedo * light;
        distance = z * ray_length;
      } else {
        radiance = background;
        const Eigen::Vector3f direction = r_wc * ray;
        if (has_floor && direction.z() > 0.0f && t_wc.z() < ceiling_height) {
          const float t = (static_cast<float>(ceiling_height) - t_wc.z()) / direction.z();
          const Eigen::Vector3f hit = t_wc + t * direction;
          if (hit.x() >= floor_lo.x() && hit.x() <= floor_hi.x() && hit.y() >= floor_lo.y() && hit.y() <= floor_hi.y()) {
            radiance = ceiling_radiance;
            if (lights.enabled) {
              const float gx = (hit.x() - lights.origin_x) / lights.spacing_x;
              const float gy = (hit.y() - lights.origin_y) / lights.spacing_y;
              const float nx = static_cast<float>(std::clamp(FloorToInt(gx + 0.5f), 0, lights.count_x - 1));
              const float ny = static_cast<float>(std::clamp(FloorToInt(gy + 0.5f), 0, lights.count_y - 1));
              const float dx = std::fabs(hit.x() - (lights.origin_x + nx * lights.spacing_x));
              const float dy = std::fabs(hit.y() - (lights.origin_y + ny * lights.spacing_y));
              if (dx < kFixtureHalfLengthM && dy < kFixtureHalfWidthM) {
                radiance = kCeilingLightTint * kFixtureRadiance;
              }
            }
            distance = t * direction.norm();
          }
        }
      }
      if (distance > 0.0f) {
        const float keep = 1.0f / (1.0f + o.haze_per_m * distance);
        radiance = radiance * keep + haze_color * (1.0f - keep);
      }
      out[3 * i + 0] = radiance.b;
      out[3 * i + 1] = radiance.g;
      out[3 * i + 2] = radiance.r;
    }
  }

  // Optics: motion blur during the exposure, then the lens point spread.
  if (o.motion_blur && o.motion_blur_length_px > 1.0) {
    const int size = static_cast<int>(std::ceil(o.motion_blur_length_px)) | 1;
    cv::Mat kernel = cv::Mat::zeros(size, size, CV_32F);
    const double angle = o.motion_blur_angle_deg * M_PI / 180.0;
    const cv::Point2d half_streak(0.5 * (o.motion_blur_length_px - 1.0) * std::cos(angle),
                                  0.5 * (o.motion_blur_length_px - 1.0) * std::sin(angle));
    const cv::Point2d centre(0.5 * (size - 1), 0.5 * (size - 1));
    cv::line(kernel, centre - half_streak, centre + half_streak, cv::Scalar(1.0), 1, cv::LINE_AA);
    kernel /= cv::sum(kernel)[0];
    cv::filter2D(linear, linear, -1, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REFLECT);
  }
  if (o.optics_blur_sigma_px > 0.0) {
    // Kernel radius 2 sigma (rounded): 3 taps at the default sigma, where the truncated tails are < 1 %.
    const int radius = std::max(1, static_cast<int>(std::lround(2.0 * o.optics_blur_sigma_px)));
    cv::GaussianBlur(linear, linear, cv::Size(2 * radius + 1, 2 * radius + 1), o.optics_blur_sigma_px,
                     o.optics_blur_sigma_px, cv::BORDER_REFLECT);
  }

  // Sensor: exposure, vignetting, tone curve, shot + read noise, 8-bit quantisation.
  uint64_t seed_state = frame_seed ^ 0x243f6a8885a308d3ULL;
  const double exposure_u = static_cast<double>(SplitMix64(seed_state) >> 11) * (1.0 / 9007199254740992.0);
  const double log_min = std::log(o.exposure_min);
  const double log_max = std::log(o.exposure_max);
  result.exposure = o.base_exposure * std::exp(log_min + (log_max - log_min) * exposure_u);
  const std::vector<float>& gaussians = GaussianTable();
  const float read_variance = static_cast<float>(o.read_noise_sigma_dn * o.read_noise_sigma_dn);
  const float shot_gain = static_cast<float>(o.shot_noise_gain);
  const bool noisy = o.read_noise_sigma_dn > 0.0 || o.shot_noise_gain > 0.0;
  const std::vector<float>& tone = ToneLut();
  const float inv_lut_max = 1.0f / kToneLutMax;
  constexpr float kLutLast = kToneLutSize - 1;
  const float inv_half_diagonal2 = static_cast<float>(1.0 / (0.25 * (double(width) * width + double(height) * height)));
  const float vignetting = static_cast<float>(o.vignetting);
  const float exposure = static_cast<float>(result.exposure);
  result.bgr.create(height, width, CV_8UC3);
  // Per row, in three simple loops (the first and last vectorise): LUT index, tone lookup, noise + quantise.
  const int row_values = 3 * width;
  std::vector<float> column_gain(width);
  std::vector<int32_t> lut_index(row_values);
  std::vector<float> row_dn(row_values);
  for (int i = 0; i < width; ++i) {
    const float dx = static_cast<float>(i - camera.cx);
    column_gain[i] = dx * dx * inv_half_diagonal2;
  }
  for (int j = 0; j < height; ++j) {
    const float* in = linear.ptr<float>(j);
    uint8_t* out = result.bgr.ptr<uint8_t>(j);
    const float dy = static_cast<float>(j - camera.cy);
    const float dy2 = dy * dy * inv_half_diagonal2;
    for (int i = 0; i < width; ++i) {
      const float gain = exposure * inv_lut_max * (1.0f - vignetting * std::min(1.0f, column_gain[i] + dy2));
      for (int k = 0; k < 3; ++k) {
        const float x = std::min(1.0f, std::max(0.0f, in[3 * i + k] * gain));
        lut_index[3 * i + k] = static_cast<int32_t>(std::sqrt(x) * kLutLast);
      }
    }
    for (int k = 0; k < row_values; ++k) row_dn[k] = tone[lut_index[k]];
    if (noisy) {
      const uint32_t offset = static_cast<uint32_t>(SplitMix64(seed_state)) & kGaussianTableMask;
      const uint32_t run = std::min<uint32_t>(row_values, (kGaussianTableMask + 1) - offset);
      AddSensorNoise(gaussians.data() + offset, static_cast<int>(run), read_variance, shot_gain, row_dn.data());
      AddSensorNoise(gaussians.data(), row_values - static_cast<int>(run), read_variance, shot_gain, row_dn.data() + run);
    }
    for (int k = 0; k < row_values; ++k) {
      out[k] = static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, row_dn[k] + 0.5f)));
    }
  }

  // Ground truth from the id buffer.
  for (int j = 0; j < height; ++j) {
    for (int i = 0; i < width; ++i) {
      const int32_t id = face_ids[static_cast<size_t>(j) * width + i];
      if (id < 0) continue;
      const int32_t slot = faces[id].box_slot;
      if (slot < 0) continue;
      BoxTally& tally = boxes[slot];
      ++tally.visible_pixels;
      tally.min_x = std::min(tally.min_x, i);
      tally.max_x = std::max(tally.max_x, i);
      tally.min_y = std::min(tally.min_y, j);
      tally.max_y = std::max(tally.max_y, j);
    }
  }
  for (const BoxTally& tally : boxes) {
    if (tally.visible_pixels < std::max(1, o.min_visible_pixels) || tally.unoccluded_pixels <= 0) continue;
    VisibleBox box;
    box.box_id = tally.box_id;
    box.x_min = static_cast<float>(tally.min_x) - 0.5f;
    box.y_min = static_cast<float>(tally.min_y) - 0.5f;
    box.x_max = static_cast<float>(tally.max_x) + 0.5f;
    box.y_max = static_cast<float>(tally.max_y) + 0.5f;
    box.visible_pixels = static_cast<int32_t>(tally.visible_pixels);
    box.unoccluded_pixels = static_cast<int32_t>(tally.unoccluded_pixels);
    box.visible_fraction =
        std::min(1.0, static_cast<double>(tally.visible_pixels) / static_cast<double>(tally.unoccluded_pixels));
    result.boxes.push_back(box);
  }

  if (o.output_depth) {
    result.depth_m.create(height, width, CV_32FC1);
    for (int j = 0; j < height; ++j) {
      float* out = result.depth_m.ptr<float>(j);
      for (int i = 0; i < width; ++i) {
        const size_t k = static_cast<size_t>(j) * width + i;
        const float inv_z = face_ids[k] >= 0 ? inverse_depth[k] : 0.0f;
        // The floor was pushed back by kFloorDepthScale for the depth test; undo it.
        const float scale = face_ids[k] >= 0 && faces[face_ids[k]].appearance == kFloorFaceAppearance ? kFloorDepthScale : 1.0f;
        out[i] = inv_z > 0.0f ? scale / inv_z : 0.0f;
      }
    }
  }
  if (o.output_object_ids) {
    result.object_ids.create(height, width, CV_32SC1);
    for (int j = 0; j < height; ++j) {
      int32_t* out = result.object_ids.ptr<int32_t>(j);
      for (int i = 0; i < width; ++i) {
        const int32_t id = face_ids[static_cast<size_t>(j) * width + i];
        out[i] = id >= 0 ? faces[id].object_id : -1;
      }
    }
  }
  return result;
}

}  // namespace rackscan::sim
