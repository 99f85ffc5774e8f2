#include "services/simulator/vehicles.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::sim {
namespace {

const Eigen::Vector3f kDarkGrey(0.04f, 0.04f, 0.045f);
const Eigen::Vector3f kCargoColor(0.35f, 0.2f, 0.08f);
// Spacing of the footprints checked along a vehicle's route when it looks out for AGVs, metres.
constexpr double kLookAheadSampleM = 0.25;
// Step along its route by which a vehicle's start is moved off another vehicle, metres.
constexpr double kStartSearchStepM = 0.25;

// A cuboid given in the vehicle frame (x forward from the footprint centre, z up from the floor).
void AddPart(const Pose2& pose, double x, double y, double z_min, double lx, double ly, double lz,
             const Eigen::Vector3f& color, int32_t id, uint32_t part, std::vector<ScenePrimitive>* out) {
  const Eigen::Vector2d c = pose.Apply(Eigen::Vector2d(x, y));
  ScenePrimitive p;
  p.cuboid.center_m = Eigen::Vector3d(c.x(), c.y(), z_min + 0.5 * lz);
  p.cuboid.size_m = Eigen::Vector3d(lx, ly, lz);
  p.cuboid.yaw_rad = pose.yaw_rad;
  p.material = Material::kVehicle;
  p.kind = PrimitiveKind::kVehicle;
  p.object_id = id;
  p.base_color = color;
  p.appearance_seed = static_cast<uint32_t>(id) * 16u + part;
  out->push_back(p);
}

}  // namespace

Footprint FootprintOf(const Cuboid& cuboid) {
  return Footprint{cuboid.center_m.head<2>(), cuboid.size_m.x(), cuboid.size_m.y(), cuboid.yaw_rad};
}

bool FootprintsOverlap(const Footprint& a, const Footprint& b, double tolerance_m) {
  const Eigen::Vector2d d = b.center_m - a.center_m;
  const double ra = 0.5 * std::hypot(a.length_m, a.width_m);
  const double rb = 0.5 * std::hypot(b.length_m, b.width_m);
  if (d.norm() > ra + rb) return false;
  const Eigen::Vector2d axes[4] = {
      {std::cos(a.yaw_rad), std::sin(a.yaw_rad)}, {-std::sin(a.yaw_rad), std::cos(a.yaw_rad)},
      {std::cos(b.yaw_rad), std::sin(b.yaw_rad)}, {-std::sin(b.yaw_rad), std::cos(b.yaw_rad)}};
  for (const Eigen::Vector2d& axis : axes) {
    const double pa = 0.5 * a.length_m * std::abs(axis.dot(axes[0])) + 0.5 * a.width_m * std::abs(axis.dot(axes[1]));
    const double pb = 0.5 * b.length_m * std::abs(axis.dot(axes[2])) + 0.5 * b.width_m * std::abs(axis.dot(axes[3]));
    if (std::abs(d.dot(axis)) >= pa + pb - tolerance_m) return false;
  }
  return true;
}

void AppendVehiclePrimitives(VehicleKind kind, int32_t id, const Pose2& pose, const Eigen::Vector3d& size_m,
                             const Eigen::Vector3f& color, std::vector<ScenePrimitive>* out) {
  const double l = size_m.x();
  const double w = size_m.y();
  const double h = size_m.z();
  switch (kind) {
    case VehicleKind::kForklift: {
      // Chassis with counterweight at the rear, overhead guard, mast and forks at the front.
      const double chassis_l = 0.65 * l;
      const double chassis_x = -0.5 * l + 0.5 * chassis_l;
      AddPart(pose, chassis_x, 0.0, 0.0, chassis_l, w, 0.45 * h, color, id, 0, out);
      AddPart(pose, chassis_x, 0.0, h - 0.06, chassis_l * 0.8, w, 0.06, kDarkGrey, id, 1, out);
      for (double side : {-1.0, 1.0}) {
        AddPart(pose, chassis_x + 0.35 * chassis_l, side * (0.5 * w - 0.04), 0.45 * h, 0.06, 0.06, 0.55 * h - 0.06,
                kDarkGrey, id, 2, out);
        AddPart(pose, 0.5 * l - 0.5 * (l - chassis_l - 0.12), side * 0.25 * w, 0.05, l - chassis_l - 0.12, 0.12,
                0.05, kDarkGrey, id, 3, out);
      }
      AddPart(pose, -0.5 * l + chassis_l + 0.06, 0.0, 0.0, 0.12, 0.8 * w, h * 0.95, kDarkGrey, id, 4, out);
      break;
    }
    case VehicleKind::kTugger:
      AddPart(pose, 0.1 * l, 0.0, 0.0, 0.8 * l, w, 0.55 * h, color, id, 0, out);
      AddPart(pose, -0.35 * l, 0.0, 0.0, 0.3 * l, w, h, color * 0.7f, id, 1, out);
      break;
    case VehicleKind::kCart:
      AddPart(pose, 0.0, 0.0, 0.0, l, w, 0.3, color, id, 0, out);
      AddPart(pose, 0.0, 0.0, 0.3, 0.85 * l, 0.85 * w, h - 0.3, kCargoColor, id, 1, out);
      break;
  }
}

absl::StatusOr<Traffic> Traffic::Create(const Warehouse& warehouse, const TrafficOptions& options) {
  if (!(options.yield_distance_m >= 0.0) || !(options.stop_distance_m >= 0.0) || !(options.reverse_after_s > 0.0)) {
    return absl::InvalidArgumentError("yield_distance_m and stop_distance_m must be >= 0 and reverse_after_s > 0");
  }
  if (!(options.acceleration_mps2 > 0.0) || !(options.braking_mps2 > 0.0)) {
    return absl::InvalidArgumentError("acceleration_mps2 and braking_mps2 must be > 0");
  }
  Traffic traffic;
  traffic.options_ = options;
  for (const VehicleScript& script : warehouse.vehicles) {
    auto path = RoutePath::Create(script.route_waypoints, /*closed=*/true, warehouse.route_corner_radius_m);
    if (!path.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("vehicle ", script.id, ": ", path.status().message()));
    }
    Vehicle v{script, *path, 0.0, 1.0, 0.0, 0.0, 0.0, Pose2{}};
    v.s_m = script.start_s_m;
    v.pose = PoseOnPath(v, v.s_m);
    // No vehicle starts in, or in the way of, another: a start drawn where this vehicle would overlap one placed
    // before it, have one in the free space it keeps ahead (yield distance plus braking distance), or stand in
    // that space of one, moves on along its route to the first clear place. Only where the whole route is
    // taken does the drawn start stay.
    auto keep_out_ahead_m = [&options](const Vehicle& vehicle) {
      const double start_speed_mps = ProfileSpeed(vehicle.script, 0.0);
      return options.yield_distance_m + start_speed_mps * start_speed_mps / (2.0 * options.braking_mps2);
    };
    std::vector<Footprint> placed;
    for (const Vehicle& other : traffic.vehicles_) placed.push_back(FootprintOf(other));
    auto clear = [&](const Vehicle& candidate) {
      if (ObstacleAhead(candidate, candidate.s_m, keep_out_ahead_m(candidate), placed)) return false;
      const std::vector<Footprint> own = {FootprintOf(candidate)};
      for (const Vehicle& other : traffic.vehicles_) {
        if (ObstacleAhead(other, other.s_m, keep_out_ahead_m(other), own)) return false;
      }
      return true;
    };
    for (double moved_m = 0.0; !clear(v) && moved_m < v.path.length_m(); moved_m += kStartSearchStepM) {
      v.s_m = script.start_s_m + moved_m;
      v.pose = PoseOnPath(v, v.s_m);
    }
    if (!clear(v)) {
      v.s_m = script.start_s_m;
      v.pose = PoseOnPath(v, v.s_m);
    }
    v.speed_mps = ProfileSpeed(script, 0.0);  // Under way when the simulation starts.
    traffic.vehicles_.push_back(std::move(v));
  }
  return traffic;
}

Pose2 Traffic::PoseOnPath(const Vehicle& v, double s_m) {
  Pose2 pose = v.path.PoseAt(s_m);
  if (v.direction < 0) pose.yaw_rad = WrapAngleRad(pose.yaw_rad + M_PI);
  return pose;
}

double Traffic::ProfileSpeed(const VehicleScript& s, double time_s) {
  return std::max(0.0, s.base_speed_mps *
                           (1.0 + s.speed_variation * std::sin(2.0 * M_PI * time_s / s.speed_period_s + s.phase_rad)));
}

Footprint Traffic::FootprintOf(const Vehicle& v) {
  return Footprint{Eigen::Vector2d(v.pose.x_m, v.pose.y_m), v.script.size_m.x(), v.script.size_m.y(), v.pose.yaw_rad};
}

bool Traffic::ObstacleAhead(const Vehicle& v, double s_m, double distance_m, absl::Span<const Footprint> obstacles) {
  // The footprints the vehicle will sweep along its route (turns included), one per sample.
  const int samples = 1 + static_cast<int>(std::ceil(distance_m / kLookAheadSampleM));
  for (int k = 0; k <= samples; ++k) {
    const Pose2 pose = PoseOnPath(v, s_m + v.direction * distance_m * k / samples);
    const Footprint footprint{Eigen::Vector2d(pose.x_m, pose.y_m), v.script.size_m.x(), v.script.size_m.y(),
                              pose.yaw_rad};
    for (const Footprint& obstacle : obstacles) {
      if (FootprintsOverlap(footprint, obstacle)) return true;
    }
  }
  return false;
}

void Traffic::Step(double time_s, double dt_s, absl::Span<const Footprint> agvs) {
  std::vector<Footprint> obstacles;
  for (Vehicle& v : vehicles_) {
    const VehicleScript& s = v.script;
    // The AGVs and the other vehicles at their poses now (those moved earlier in this step at their new ones).
    // Of two that overlap already, only the one with the higher id yields, so that the other drives out.
    obstacles.assign(agvs.begin(), agvs.end());
    const Footprint own = FootprintOf(v);
    for (const Vehicle& other : vehicles_) {
      if (&other == &v) continue;
      const Footprint footprint = FootprintOf(other);
      if (!FootprintsOverlap(own, footprint) || other.script.id < v.script.id) obstacles.push_back(footprint);
    }
    const double braking_distance_m = v.speed_mps * v.speed_mps / (2.0 * options_.braking_mps2);
    double speed = v.speed_mps;
    if (ObstacleAhead(v, v.s_m, options_.yield_distance_m + braking_distance_m, obstacles)) {
      speed = std::max(0.0, speed - options_.braking_mps2 * dt_s);
    } else {
      const double wanted = ProfileSpeed(s, time_s);
      speed = speed < wanted ? std::min(wanted, speed + options_.acceleration_mps2 * dt_s)
                             : std::max(wanted, speed - options_.braking_mps2 * dt_s);
    }
    const double next_s = v.s_m + v.direction * speed * dt_s;
    const Pose2 next_pose = PoseOnPath(v, next_s);
    if (speed > 0.0 && ObstacleAhead(v, next_s, options_.stop_distance_m, obstacles)) speed = 0.0;
    const double previous_yaw = v.pose.yaw_rad;
    v.speed_mps = speed;
    if (speed == 0.0) {
      v.held_s += dt_s;
      v.yaw_rate_radps = 0.0;
      if (v.held_s >= options_.reverse_after_s) {
        v.direction = -v.direction;
        v.held_s = 0.0;
        v.pose = PoseOnPath(v, v.s_m);
      }
      continue;
    }
    v.held_s = 0.0;
    v.s_m = next_s;
    v.pose = next_pose;
    v.yaw_rate_radps = dt_s > 0.0 ? WrapAngleRad(next_pose.yaw_rad - previous_yaw) / dt_s : 0.0;
  }
}

std::vector<VehicleState> Traffic::States() const {
  std::vector<VehicleState> states;
  for (const Vehicle& v : vehicles_) {
    VehicleState state;
    state.id = v.script.id;
    state.kind = VehicleKindName(v.script.kind);
    state.pose = v.pose;
    state.velocity_mps = v.speed_mps * Eigen::Vector2d(std::cos(v.pose.yaw_rad), std::sin(v.pose.yaw_rad));
    state.yaw_rate_radps = v.yaw_rate_radps;
    state.size_m = v.script.size_m;
    states.push_back(state);
  }
  return states;
}

void Traffic::AppendPrimitives(std::vector<ScenePrimitive>* out) const {
  for (const Vehicle& v : vehicles_) {
    AppendVehiclePrimitives(v.script.kind, v.script.id, v.pose, v.script.size_m, v.script.color, out);
  }
}

std::vector<Footprint> Traffic::Footprints() const {
  std::vector<Footprint> out;
  for (const Vehicle& v : vehicles_) out.push_back(FootprintOf(v));
  return out;
}

}  // namespace rackscan::sim
