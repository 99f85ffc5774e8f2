#include "services/simulator/lidar.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "services/simulator/sim_random.h"

namespace rackscan::sim {
namespace {

constexpr int kMaxLayers = 512;
constexpr int kMaxColumns = 16384;
constexpr float kAmbientIntensity = 0.15f;  // share of the reflectivity returned at grazing incidence

}  // namespace

Rigid3 LidarSpec::base_from_sensor() const {
  return Pose2{x_m, y_m, yaw_rad}.ToRigid3() * Eigen::Translation3d(0.0, 0.0, z_m);
}

LidarRigOptions DefaultAgvLidarRig() {
  LidarRigOptions options;
  LidarSpec front;
  front.name = "lidar_front";
  front.x_m = 1.45;
  front.z_m = 2.05;
  LidarSpec back = front;
  back.name = "lidar_back";
  back.x_m = -0.65;
  back.yaw_rad = M_PI;
  options.sensors = {front, back};
  return options;
}

LidarRig::LidarRig(const LidarRigOptions& options) : options_(options) {
  for (const LidarSpec& spec : options_.sensors) {
    std::vector<double> slopes;
    std::vector<double> cos_e;
    std::vector<double> sin_e;
    const double fov_rad = spec.vertical_fov_deg * M_PI / 180.0;
    for (int layer = 0; layer < spec.layers; ++layer) {
      const double elevation =
          spec.layers == 1 ? 0.0 : -0.5 * fov_rad + fov_rad * layer / static_cast<double>(spec.layers - 1);
      slopes.push_back(std::tan(elevation));
      cos_e.push_back(std::cos(elevation));
      sin_e.push_back(std::sin(elevation));
    }
    std::vector<double> secants;
    std::vector<double> inverse;
    for (double m : slopes) {
      secants.push_back(std::sqrt(1.0 + m * m));
      inverse.push_back(1.0 / m);
    }
    secants_.push_back(std::move(secants));
    inverse_slopes_.push_back(std::move(inverse));
    slopes_.push_back(std::move(slopes));
    cos_elevation_.push_back(std::move(cos_e));
    sin_elevation_.push_back(std::move(sin_e));
  }
}

absl::StatusOr<LidarRig> LidarRig::Create(const LidarRigOptions& options) {
  if (options.sensors.empty()) return absl::InvalidArgumentError("the lidar rig needs at least one sensor");
  for (const LidarSpec& s : options.sensors) {
    const std::string who = absl::StrCat("lidar '", s.name, "': ");
    if (s.layers < 1 || s.layers > kMaxLayers) {
      return absl::InvalidArgumentError(absl::StrCat(who, "layers must be in [1, ", kMaxLayers, "]"));
    }
    if (s.columns < 1 || s.columns > kMaxColumns) {
      return absl::InvalidArgumentError(absl::StrCat(who, "columns must be in [1, ", kMaxColumns, "]"));
    }
    if (!(s.vertical_fov_deg > 0.0 && s.vertical_fov_deg < 180.0)) {
      return absl::InvalidArgumentError(absl::StrCat(who, "vertical_fov_deg must be in (0, 180)"));
    }
    if (!(s.max_range_m > 0.0) || !std::isfinite(s.max_range_m) || !(s.min_range_m >= 0.0) ||
        s.min_range_m >= s.max_range_m) {
      return absl::InvalidArgumentError(absl::StrCat(who, "need 0 <= min_range_m < max_range_m < inf"));
    }
    if (!(s.range_noise_stddev_m >= 0.0) || !std::isfinite(s.range_noise_stddev_m)) {
      return absl::InvalidArgumentError(absl::StrCat(who, "range_noise_stddev_m must be >= 0"));
    }
    if (!(s.dropout_probability >= 0.0 && s.dropout_probability <= 1.0)) {
      return absl::InvalidArgumentError(absl::StrCat(who, "dropout_probability must be in [0, 1]"));
    }
    if (!std::isfinite(s.x_m) || !std::isfinite(s.y_m) || !std::isfinite(s.z_m) || !std::isfinite(s.yaw_rad)) {
      return absl::InvalidArgumentError(absl::StrCat(who, "the mounting pose must be finite"));
    }
  }
  return LidarRig(options);
}

absl::Status LidarRig::Scan(const SceneRayCaster& caster, absl::Span<const ScenePrimitive> dynamic,
                            const Pose2& world_from_base, int32_t ego_object_id, uint64_t noise_seed,
                            LidarScan* scan) {
  if (!std::isfinite(world_from_base.x_m) || !std::isfinite(world_from_base.y_m) ||
      !std::isfinite(world_from_base.yaw_rad)) {
    return absl::InvalidArgumentError("world_from_base must be finite");
  }
  scan->cloud.frame = "base_link";
  scan->cloud.points.clear();
  scan->cloud.rings.clear();
  scan->cloud.object_ids.clear();
  scan->primitive_targets.clear();
  scan->rays_cast = 0;
  const int32_t num_static = static_cast<int32_t>(caster.num_static());
  const auto& prims = caster.scene().primitives;
  SplitMix64 rng(noise_seed);
  const SceneRayCaster::DynamicSet dynamic_set = caster.PrepareDynamic(dynamic);
  size_t expected_points = 0;
  for (const LidarSpec& spec : options_.sensors) expected_points += static_cast<size_t>(spec.layers) * spec.columns;
  scan->cloud.points.reserve(expected_points);
  scan->cloud.rings.reserve(expected_points);
  scan->primitive_targets.reserve(expected_points);
  if (options_.with_object_ids) scan->cloud.object_ids.reserve(expected_points);
  for (size_t s = 0; s < options_.sensors.size(); ++s) {
    const LidarSpec& spec = options_.sensors[s];
    const Eigen::Vector2d origin_xy = world_from_base.Apply(Eigen::Vector2d(spec.x_m, spec.y_m));
    const double sensor_yaw_world = world_from_base.yaw_rad + spec.yaw_rad;
    const double cs = std::cos(spec.yaw_rad);
    const double sn = std::sin(spec.yaw_rad);
    RayFan fan;
    fan.origin_m = Eigen::Vector3d(origin_xy.x(), origin_xy.y(), spec.z_m);
    fan.slopes = slopes_[s];
    fan.secants = secants_[s];
    fan.inverse_slopes = inverse_slopes_[s];
    fan.max_range_m = spec.max_range_m;
    const std::vector<double>& cos_e = cos_elevation_[s];
    const std::vector<double>& sin_e = sin_elevation_[s];
    for (int column = 0; column < spec.columns; ++column) {
      const double azimuth_sensor = 2.0 * M_PI * column / spec.columns;
      fan.azimuth_rad = sensor_yaw_world + azimuth_sensor;
      caster.CastFan(fan, dynamic_set, &scratch_, &hits_);
      scan->rays_cast += static_cast<int64_t>(hits_.size());
      const double ca = std::cos(azimuth_sensor);
      const double sa = std::sin(azimuth_sensor);
      const Eigen::Vector3d ray_dir_world_h(std::cos(fan.azimuth_rad), std::sin(fan.azimuth_rad), 0.0);
      for (int layer = 0; layer < spec.layers; ++layer) {
        const RayHit& hit = hits_[static_cast<size_t>(layer)];
        if (hit.target == kHitNone) continue;
        int32_t object_id = -1;
        Material material = Material::kFloor;
        if (hit.target >= num_static) {
          const ScenePrimitive& p = dynamic[static_cast<size_t>(hit.target - num_static)];
          if (p.object_id == ego_object_id) continue;  // self-hit on the own body
          object_id = p.object_id;
          material = p.material;
        } else if (hit.target >= 0) {
          const ScenePrimitive& p = prims[static_cast<size_t>(hit.target)];
          object_id = p.kind == PrimitiveKind::kStatic ? -1 : p.object_id;
          material = p.material;
        }
        if (hit.range_m < spec.min_range_m) continue;
        // Draw both random numbers for every return so the noise of a ray does not depend on others.
        const double u = rng.NextUniform();
        const double noise = spec.range_noise_stddev_m * rng.NextApproxGaussian();
        if (u < spec.dropout_probability) continue;
        const double range = std::max(spec.min_range_m, hit.range_m + noise);
        // Direction in the sensor frame, then into base_link.
        const double hx = cos_e[static_cast<size_t>(layer)] * ca;
        const double hy = cos_e[static_cast<size_t>(layer)] * sa;
        const double hz = sin_e[static_cast<size_t>(layer)];
        const double px = spec.x_m + range * (cs * hx - sn * hy);
        const double py = spec.y_m + range * (sn * hx + cs * hy);
        const double pz = spec.z_m + range * hz;
        const Eigen::Vector3d dir_world(ray_dir_world_h.x() * cos_e[static_cast<size_t>(layer)],
                                        ray_dir_world_h.y() * cos_e[static_cast<size_t>(layer)], hz);
        const float incidence = std::abs(hit.normal_world.dot(dir_world.cast<float>()));
        const float reflectivity = LidarReflectivity(material);
        const float intensity =
            std::min(1.0f, reflectivity * (kAmbientIntensity + (1.0f - kAmbientIntensity) * incidence));
        scan->cloud.points.push_back(CloudPoint{static_cast<float>(px), static_cast<float>(py),
                                                static_cast<float>(pz), intensity});
        scan->cloud.rings.push_back(layer);
        if (options_.with_object_ids) scan->cloud.object_ids.push_back(object_id);
        scan->primitive_targets.push_back(hit.target);
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace rackscan::sim
