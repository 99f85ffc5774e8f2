#include "services/simulator/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "services/simulator/sim_random.h"

namespace rackscan::sim {
namespace {

constexpr double kMinObstacleHeightM = 0.05;   // lower primitives (floor marks) never block the body
constexpr double kRouteSearchWindowM = 4.0;    // route progress search window around the last position
constexpr double kStartSearchStepM = 0.5;      // start poses slide along the route until free
constexpr int kMaxStartSearchSteps = 400;
// agv-1 starts this far along the sweep route: past the first fillet, at the entry of aisle 1, facing it.
constexpr double kFirstStartArcLengthM = 4.5;
constexpr double kMaxStepDurationS = 3600.0;
constexpr double kStandingVehicleClearanceM = 0.3;
const Eigen::Vector3f kAgvColor(0.75f, 0.6f, 0.05f);

// Seed stream tags, so different random draws of the same frame never share a stream.
constexpr uint64_t kCameraStream = 1;
constexpr uint64_t kLidarStream = 2;
constexpr uint64_t kLocalizationStream = 3;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// CPU time of the calling thread, seconds.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

int64_t StepsPerSample(double rate_hz, double dt_s) {
  if (rate_hz <= 0.0) return 0;
  return std::max<int64_t>(1, std::llround(1.0 / (rate_hz * dt_s)));
}

}  // namespace

std::string CollisionTargetName(CollisionTarget target) {
  switch (target) {
    case CollisionTarget::kStatic: return "static";
    case CollisionTarget::kBox: return "box";
    case CollisionTarget::kVehicle: return "vehicle";
    case CollisionTarget::kAgv: return "agv";
    case CollisionTarget::kOutOfBounds: return "out_of_bounds";
  }
  return "static";
}

absl::StatusOr<std::unique_ptr<Simulator>> Simulator::Create(const SimulatorOptions& options) {
  if (options.num_agvs < 1 || options.num_agvs > 64) {
    return absl::InvalidArgumentError(absl::StrCat("num_agvs must be in [1, 64], got ", options.num_agvs));
  }
  if (!(options.physics_step_s > 0.0 && options.physics_step_s <= 0.1)) {
    return absl::InvalidArgumentError("physics_step_s must be in (0, 0.1] seconds");
  }
  if (!(options.camera_rate_hz >= 0.0 && options.camera_rate_hz <= 1.0 / options.physics_step_s) ||
      !(options.lidar_rate_hz >= 0.0 && options.lidar_rate_hz <= 1.0 / options.physics_step_s)) {
    return absl::InvalidArgumentError("camera_rate_hz and lidar_rate_hz must be in [0, 1 / physics_step_s]");
  }
  if (!(options.localization_noise_xy_m >= 0.0) || !(options.localization_noise_yaw_rad >= 0.0)) {
    return absl::InvalidArgumentError("localization noise must be >= 0");
  }
  const AgvBodyOptions& body = options.body;
  if (!(body.length_m > 0.0 && body.width_m > 0.0 && body.height_m > 0.0) || !std::isfinite(body.center_x_m)) {
    return absl::InvalidArgumentError("the AGV body needs positive length, width and height");
  }
  const CameraMountOptions& cam = options.camera;
  if (cam.width_px < 1 || cam.height_px < 1 || !(cam.horizontal_fov_deg > 0.0 && cam.horizontal_fov_deg < 179.0)) {
    return absl::InvalidArgumentError("camera needs a positive size and a horizontal FOV in (0, 179) degrees");
  }
  if (!(options.route.lookahead_m > 0.0) || !(options.route.cruise_speed_mps > 0.0) ||
      !(options.route.turn_speed_mps > 0.0)) {
    return absl::InvalidArgumentError("route lookahead and speeds must be > 0");
  }
  auto model = kinematics::BicycleModel::Create(options.kinematics);
  if (!model.ok()) return model.status();
  if (options.route.cruise_speed_mps > options.kinematics.max_speed_mps ||
      options.route.turn_speed_mps > options.kinematics.max_speed_mps) {
    return absl::InvalidArgumentError("route speeds exceed the kinematic max_speed_mps");
  }
  const WarehouseOptions warehouse_options =
      options.warehouse_options.has_value() ? *options.warehouse_options : OptionsForPreset(options.warehouse);
  auto warehouse = GenerateWarehouse(options.seed, warehouse_options, options.warehouse);
  if (!warehouse.ok()) return warehouse.status();
  auto caster = SceneRayCaster::Create(warehouse->static_scene, options.ray_caster);
  if (!caster.ok()) return caster.status();
  auto traffic = Traffic::Create(*warehouse, options.traffic);
  if (!traffic.ok()) return traffic.status();
  auto lidar = LidarRig::Create(options.lidar);
  if (!lidar.ok()) return lidar.status();
  auto route = RoutePath::Create(warehouse->sweep_route, /*closed=*/true, warehouse->route_corner_radius_m);
  if (!route.ok()) return route.status();

  std::unique_ptr<Simulator> sim(new Simulator(options, *std::move(warehouse), *std::move(caster),
                                               *std::move(traffic), *model, *std::move(lidar), *std::move(route)));
  // Start poses: spread along the sweep route, slid forwards until the body is free.
  const double spacing_m = sim->route_.length_m() / options.num_agvs;
  for (int k = 0; k < options.num_agvs; ++k) {
    Agv agv;
    agv.state.id = absl::StrCat("agv-", k + 1);
    agv.state.object_id = kAgvIdBase + k + 1;
    agv.state.following_route = options.start_on_route;
    double s = kFirstStartArcLengthM + k * spacing_m;
    bool placed = false;
    for (int attempt = 0; attempt < kMaxStartSearchSteps && !placed; ++attempt, s += kStartSearchStepM) {
      agv.state.pose = sim->route_.PoseAt(s);
      agv.route_s_m = s;
      placed = !sim->FindCollision(agv, agv.state.pose).has_value();
    }
    if (!placed) return absl::FailedPreconditionError(absl::StrCat("no free start pose for ", agv.state.id));
    sim->agvs_.push_back(agv);
  }
  return sim;
}

Simulator::Simulator(const SimulatorOptions& options, Warehouse warehouse, SceneRayCaster caster, Traffic traffic,
                     kinematics::BicycleModel model, LidarRig lidar, RoutePath route)
    : options_(options),
      warehouse_(std::move(warehouse)),
      caster_(std::move(caster)),
      traffic_(std::move(traffic)),
      model_(model),
      lidar_(std::move(lidar)),
      route_(std::move(route)),
      renderer_(options.render) {
  const auto& prims = warehouse_.static_scene.primitives;
  for (size_t i = 0; i < prims.size(); ++i) {
    const Cuboid& c = prims[i].cuboid;
    const double z_min = c.center_m.z() - 0.5 * c.size_m.z();
    const double z_max = c.center_m.z() + 0.5 * c.size_m.z();
    if (z_max < kMinObstacleHeightM || z_min > options_.body.height_m) continue;
    obstacles_.emplace_back(static_cast<int32_t>(i), FootprintOf(c));
  }
  next_camera_step_ = StepsPerSample(options_.camera_rate_hz, options_.physics_step_s);
  next_lidar_step_ = StepsPerSample(options_.lidar_rate_hz, options_.physics_step_s);
}

std::vector<std::string> Simulator::agv_ids() const {
  std::vector<std::string> ids;
  for (const Agv& agv : agvs_) ids.push_back(agv.state.id);
  return ids;
}

absl::StatusOr<Simulator::Agv*> Simulator::FindAgv(const std::string& agv_id) {
  for (Agv& agv : agvs_) {
    if (agv.state.id == agv_id) return &agv;
  }
  return absl::NotFoundError(absl::StrCat("no AGV '", agv_id, "' in the simulation"));
}

absl::StatusOr<const Simulator::Agv*> Simulator::FindAgv(const std::string& agv_id) const {
  for (const Agv& agv : agvs_) {
    if (agv.state.id == agv_id) return &agv;
  }
  return absl::NotFoundError(absl::StrCat("no AGV '", agv_id, "' in the simulation"));
}

absl::Status Simulator::SetDriveCommand(const std::string& agv_id, const kinematics::DriveCommand& command) {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  if (absl::Status status = model_.ValidateCommand(command); !status.ok()) return status;
  (*agv)->command = command;
  (*agv)->state.following_route = false;
  return absl::OkStatus();
}

absl::Status Simulator::SetAction(const std::string& agv_id, int action_index) {
  auto command = kinematics::CommandForAction(action_index);
  if (!command.ok()) return command.status();
  return SetDriveCommand(agv_id, *command);
}

absl::Status Simulator::FollowRoute(const std::string& agv_id) {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  (*agv)->state.following_route = true;
  (*agv)->route_s_m = route_.NearestArcLength(
      Eigen::Vector2d((*agv)->state.pose.x_m, (*agv)->state.pose.y_m), 0.0, 0.0);
  return absl::OkStatus();
}

absl::Status Simulator::SetPose(const std::string& agv_id, const Pose2& pose) {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_rad)) {
    return absl::InvalidArgumentError("pose must be finite");
  }
  if (auto hit = FindCollision(**agv, pose); hit.has_value()) {
    return absl::InvalidArgumentError(absl::StrCat("the body of ", agv_id, " would overlap a ",
                                                   CollisionTargetName(hit->target), " object at that pose"));
  }
  (*agv)->state.pose = pose;
  (*agv)->state.blocked = false;
  return absl::OkStatus();
}

Footprint Simulator::BodyFootprint(const Pose2& pose) const {
  return Footprint{pose.Apply(Eigen::Vector2d(options_.body.center_x_m, 0.0)), options_.body.length_m,
                   options_.body.width_m, pose.yaw_rad};
}

std::optional<CollisionEvent> Simulator::FindCollision(const Agv& agv, const Pose2& pose) const {
  const Footprint body = BodyFootprint(pose);
  CollisionEvent event;
  event.agv_id = agv.state.id;
  event.pose = agv.state.pose;
  event.stamp_s = time_s_;
  const Eigen::Vector2d& lo = warehouse_.static_scene.floor_min_m;
  const Eigen::Vector2d& hi = warehouse_.static_scene.floor_max_m;
  const double c = std::cos(body.yaw_rad);
  const double s = std::sin(body.yaw_rad);
  for (double sx : {-0.5, 0.5}) {
    for (double sy : {-0.5, 0.5}) {
      const Eigen::Vector2d corner =
          body.center_m + Eigen::Vector2d(c * sx * body.length_m - s * sy * body.width_m,
                                          s * sx * body.length_m + c * sy * body.width_m);
      if ((corner.array() < lo.array()).any() || (corner.array() > hi.array()).any()) {
        event.target = CollisionTarget::kOutOfBounds;
        return event;
      }
    }
  }
  const auto& prims = warehouse_.static_scene.primitives;
  for (const auto& [index, footprint] : obstacles_) {
    if (!FootprintsOverlap(body, footprint)) continue;
    const ScenePrimitive& p = prims[static_cast<size_t>(index)];
    event.target = p.kind == PrimitiveKind::kBox ? CollisionTarget::kBox : CollisionTarget::kStatic;
    event.object_id = p.kind == PrimitiveKind::kBox ? p.object_id : -1;
    event.primitive_index = index;
    return event;
  }
  const std::vector<Footprint> vehicles = traffic_.Footprints();
  const std::vector<VehicleState> states = traffic_.States();
  for (size_t i = 0; i < vehicles.size(); ++i) {
    if (FootprintsOverlap(body, vehicles[i])) {
      event.target = CollisionTarget::kVehicle;
      event.object_id = states[i].id;
      event.target_speed_mps = states[i].velocity_mps.norm();
      return event;
    }
  }
  for (const Agv& other : agvs_) {
    if (other.state.id == agv.state.id) continue;
    if (FootprintsOverlap(body, BodyFootprint(other.state.pose))) {
      event.target = CollisionTarget::kAgv;
      event.object_id = other.state.object_id;
      event.target_speed_mps = std::abs(other.state.command.speed_mps);
      return event;
    }
  }
  return std::nullopt;
}

kinematics::DriveCommand Simulator::RouteCommand(Agv* agv) const {
  const RouteFollowerOptions& r = options_.route;
  const Pose2& pose = agv->state.pose;
  agv->route_s_m = route_.NearestArcLength(Eigen::Vector2d(pose.x_m, pose.y_m), agv->route_s_m, kRouteSearchWindowM);
  const Eigen::Vector2d target = route_.PointAt(agv->route_s_m + r.lookahead_m);
  const Eigen::Vector2d local = pose.Inverse().Apply(target);
  const double distance = std::max(local.norm(), 1e-3);
  const double alpha = std::atan2(local.y(), local.x());
  const double curvature = 2.0 * std::sin(alpha) / distance;
  const double max_steer = options_.kinematics.max_steering_rad;
  kinematics::DriveCommand command;
  command.steering_rad = std::clamp(model_.SteeringForCurvature(curvature), -max_steer, max_steer);
  command.speed_mps = std::abs(command.steering_rad) > r.turn_steering_rad ? r.turn_speed_mps : r.cruise_speed_mps;
  // Safety stop: anything moving in the stretch just ahead of the body.
  Footprint ahead = BodyFootprint(pose);
  ahead.center_m += 0.5 * r.safety_distance_m * Eigen::Vector2d(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
  ahead.length_m += r.safety_distance_m;
  // A moving vehicle ahead stops the AGV. A vehicle standing still (yielding to this AGV) only stops it when
  // the body would come within kStandingVehicleClearanceM of it on the next stretch: the AGV has priority.
  const std::vector<Footprint> vehicle_footprints = traffic_.Footprints();
  const std::vector<VehicleState> vehicle_states = traffic_.States();
  Footprint near_ahead = BodyFootprint(pose);
  near_ahead.center_m += 0.5 * kStandingVehicleClearanceM * Eigen::Vector2d(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
  near_ahead.length_m += kStandingVehicleClearanceM;
  near_ahead.width_m += kStandingVehicleClearanceM;
  for (size_t i = 0; i < vehicle_footprints.size(); ++i) {
    if (!FootprintsOverlap(ahead, vehicle_footprints[i])) continue;
    const bool standing = vehicle_states[i].velocity_mps.norm() == 0.0;
    if (!standing || FootprintsOverlap(near_ahead, vehicle_footprints[i])) command.speed_mps = 0.0;
  }
  // Another AGV ahead stops this one, except when each has the other ahead (a meeting): then the AGV with the
  // lower id drives on and the other waits.
  for (const Agv& other : agvs_) {
    if (&other == agv || !FootprintsOverlap(ahead, BodyFootprint(other.state.pose))) continue;
    Footprint other_ahead = BodyFootprint(other.state.pose);
    other_ahead.center_m += 0.5 * r.safety_distance_m *
                            Eigen::Vector2d(std::cos(other.state.pose.yaw_rad), std::sin(other.state.pose.yaw_rad));
    other_ahead.length_m += r.safety_distance_m;
    const bool mutual = other.state.following_route && FootprintsOverlap(other_ahead, BodyFootprint(pose));
    if (!(mutual && agv->state.object_id < other.state.object_id)) command.speed_mps = 0.0;
  }
  return command;
}

void Simulator::PhysicsStep() {
  const double dt = options_.physics_step_s;
  std::vector<Footprint> agv_footprints;
  for (const Agv& agv : agvs_) agv_footprints.push_back(BodyFootprint(agv.state.pose));
  traffic_.Step(time_s_, dt, agv_footprints);
  time_s_ = (step_index_ + 1) * dt;
  for (Agv& agv : agvs_) {
    const kinematics::DriveCommand command = agv.state.following_route ? RouteCommand(&agv) : agv.command;
    const Pose2 next = model_.IntegrateUnchecked(agv.state.pose, command, dt);
    if (command.speed_mps == 0.0) {
      agv.state.command = command;
      continue;
    }
    if (auto hit = FindCollision(agv, next); hit.has_value()) {
      if (!agv.state.blocked) {
        hit->stamp_s = time_s_;
        collisions_.push_back(*hit);
        ++agv.state.collisions;
      }
      agv.state.blocked = true;
      agv.state.command = kinematics::DriveCommand{0.0, command.steering_rad};
      continue;
    }
    agv.state.blocked = false;
    agv.state.odometry_m += std::abs(command.speed_mps) * dt;
    agv.state.pose = next;
    agv.state.command = command;
  }
  ++step_index_;
}

absl::StatusOr<std::vector<SensorFrame>> Simulator::Step(double duration_s, bool capture) {
  if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > kMaxStepDurationS) {
    return absl::InvalidArgumentError(
        absl::StrCat("duration_s must be in (0, ", kMaxStepDurationS, "] seconds, got ", duration_s));
  }
  const int64_t steps = std::max<int64_t>(1, std::llround(duration_s / options_.physics_step_s));
  const int64_t camera_every = StepsPerSample(options_.camera_rate_hz, options_.physics_step_s);
  const int64_t lidar_every = StepsPerSample(options_.lidar_rate_hz, options_.physics_step_s);
  std::vector<SensorFrame> frames;
  for (int64_t i = 0; i < steps; ++i) {
    PhysicsStep();
    const bool camera_due = camera_every > 0 && step_index_ >= next_camera_step_;
    const bool lidar_due = lidar_every > 0 && step_index_ >= next_lidar_step_;
    if (camera_due) next_camera_step_ += camera_every;
    if (lidar_due) next_lidar_step_ += lidar_every;
    if ((!camera_due && !lidar_due) || !capture) continue;
    for (Agv& agv : agvs_) {
      auto frame = MakeFrame(&agv, camera_due, lidar_due);
      if (!frame.ok()) return frame.status();
      frames.push_back(*std::move(frame));
    }
  }
  return frames;
}

absl::StatusOr<SensorFrame> Simulator::CaptureFrame(const std::string& agv_id) {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  return MakeFrame(*agv, options_.camera_rate_hz > 0.0, options_.lidar_rate_hz > 0.0);
}

absl::StatusOr<AgvState> Simulator::agv_state(const std::string& agv_id) const {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  return (*agv)->state;
}

void Simulator::AppendAgvPrimitives(const Agv& agv, std::vector<ScenePrimitive>* out) const {
  ScenePrimitive body;
  const Footprint f = BodyFootprint(agv.state.pose);
  body.cuboid.center_m = Eigen::Vector3d(f.center_m.x(), f.center_m.y(), 0.5 * options_.body.height_m);
  body.cuboid.size_m = Eigen::Vector3d(options_.body.length_m, options_.body.width_m, options_.body.height_m);
  body.cuboid.yaw_rad = agv.state.pose.yaw_rad;
  body.material = Material::kVehicle;
  body.kind = PrimitiveKind::kVehicle;
  body.object_id = agv.state.object_id;
  body.base_color = kAgvColor;
  body.appearance_seed = static_cast<uint32_t>(agv.state.object_id);
  out->push_back(body);
}

std::vector<VehicleState> Simulator::VehicleStates() const {
  std::vector<VehicleState> states = traffic_.States();
  for (const Agv& agv : agvs_) {
    VehicleState s;
    s.id = agv.state.object_id;
    s.kind = "agv";
    const Footprint f = BodyFootprint(agv.state.pose);
    s.pose = Pose2{f.center_m.x(), f.center_m.y(), agv.state.pose.yaw_rad};
    const double v = agv.state.command.speed_mps;
    const double yaw_rate = model_.YawRate(agv.state.command);
    const double c = std::cos(agv.state.pose.yaw_rad);
    const double sn = std::sin(agv.state.pose.yaw_rad);
    // Velocity of the body centre: base_link velocity plus yaw rate x lever arm.
    s.velocity_mps = v * Eigen::Vector2d(c, sn) + yaw_rate * options_.body.center_x_m * Eigen::Vector2d(-sn, c);
    s.yaw_rate_radps = yaw_rate;
    s.size_m = Eigen::Vector3d(options_.body.length_m, options_.body.width_m, options_.body.height_m);
    states.push_back(s);
  }
  return states;
}

Scene Simulator::SceneFor(const std::string& viewer_agv_id) const {
  Scene scene = warehouse_.static_scene;
  traffic_.AppendPrimitives(&scene.primitives);
  for (const Agv& agv : agvs_) {
    if (agv.state.id != viewer_agv_id) AppendAgvPrimitives(agv, &scene.primitives);
  }
  return scene;
}

Rigid3 Simulator::BaseFromCamera() const {
  const CameraMountOptions& m = options_.camera;
  Rigid3 base_from_camera = Rigid3::Identity();
  base_from_camera.translation() = Eigen::Vector3d(m.x_m, m.y_m, m.z_m);
  base_from_camera.linear() =
      Eigen::AngleAxisd(m.pitch_rad, Eigen::Vector3d::UnitY()).toRotationMatrix() * BodyFromOpticalRotation();
  return base_from_camera;
}

absl::StatusOr<PinholeCamera> Simulator::CameraFor(const std::string& agv_id) const {
  auto agv = FindAgv(agv_id);
  if (!agv.ok()) return agv.status();
  const CameraMountOptions& m = options_.camera;
  return PinholeCamera::FromHorizontalFov(m.width_px, m.height_px, m.horizontal_fov_deg,
                                          (*agv)->state.pose.ToRigid3() * BaseFromCamera());
}

absl::StatusOr<SensorFrame> Simulator::MakeFrame(Agv* agv, bool with_camera, bool with_lidar) {
  const uint64_t agv_index = static_cast<uint64_t>(agv->state.object_id - kAgvIdBase);
  SensorFrame frame;
  frame.vehicle_id = agv->state.id;
  frame.sequence = ++agv->sequence;
  frame.stamp_s = time_s_;
  frame.true_pose = agv->state.pose;
  frame.speed_mps = agv->state.command.speed_mps;
  frame.steering_rad = agv->state.command.steering_rad;
  frame.blocked = agv->state.blocked;
  const uint64_t frame_key = agv_index * 100000000ULL + static_cast<uint64_t>(frame.sequence);
  SplitMix64 localization_rng(MixSeed(options_.seed, kLocalizationStream, frame_key));
  frame.localization_pose = Pose2{
      frame.true_pose.x_m + options_.localization_noise_xy_m * localization_rng.NextGaussian(),
      frame.true_pose.y_m + options_.localization_noise_xy_m * localization_rng.NextGaussian(),
      WrapAngleRad(frame.true_pose.yaw_rad + options_.localization_noise_yaw_rad * localization_rng.NextGaussian())};
  frame.base_from_camera = BaseFromCamera();
  for (const VehicleState& state : VehicleStates()) {
    if (state.id != agv->state.object_id) frame.truth.vehicles.push_back(state);
  }
  const auto wall_start = std::chrono::steady_clock::now();
  if (with_camera) {
    const double start = ThreadCpuSeconds();
    auto camera = CameraFor(agv->state.id);
    if (!camera.ok()) return camera.status();
    frame.camera = *camera;
    auto image = renderer_.Render(SceneFor(agv->state.id), frame.camera, MixSeed(options_.seed, kCameraStream, frame_key));
    if (!image.ok()) return image.status();
    frame.has_image = true;
    frame.image_bgr = image->bgr;
    frame.truth.visible_boxes = image->boxes;
    for (const VisibleBox& box : image->boxes) {
      const size_t index = static_cast<size_t>(box.box_id - 1);
      frame.truth.visible_box_location_codes.push_back(
          box.box_id >= 1 && index < warehouse_.boxes.size() ? warehouse_.boxes[index].location_code : "");
    }
    camera_cpu_seconds_ += ThreadCpuSeconds() - start;
  }
  if (with_lidar) {
    const double start = ThreadCpuSeconds();
    std::vector<ScenePrimitive> dynamic;
    traffic_.AppendPrimitives(&dynamic);
    for (const Agv& other : agvs_) AppendAgvPrimitives(other, &dynamic);
    LidarScan scan;
    if (absl::Status status = lidar_.Scan(caster_, dynamic, frame.true_pose, agv->state.object_id,
                                          MixSeed(options_.seed, kLidarStream, frame_key), &scan);
        !status.ok()) {
      return status;
    }
    frame.has_lidar = true;
    frame.lidar = std::move(scan.cloud);
    lidar_cpu_seconds_ += ThreadCpuSeconds() - start;
  }
  sensor_wall_seconds_ += SecondsSince(wall_start);
  return frame;
}

nlohmann::json Pose2ToJson(const Pose2& pose) {
  return nlohmann::json{{"x_m", pose.x_m}, {"y_m", pose.y_m}, {"yaw_rad", pose.yaw_rad}};
}

nlohmann::json VehicleStateToJson(const VehicleState& state) {
  return nlohmann::json{{"id", state.id},
                        {"kind", state.kind},
                        {"pose", Pose2ToJson(state.pose)},
                        {"velocity_mps", {state.velocity_mps.x(), state.velocity_mps.y()}},
                        {"yaw_rate_radps", state.yaw_rate_radps},
                        {"size_m", {state.size_m.x(), state.size_m.y(), state.size_m.z()}}};
}

namespace {

nlohmann::json RigidToJson(const Rigid3& t) {
  const Eigen::Quaterniond q(t.linear());
  return nlohmann::json{{"translation_m", {t.translation().x(), t.translation().y(), t.translation().z()}},
                        {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

}  // namespace

nlohmann::json FrameGroundTruthToJson(const SensorFrame& frame, const SimulatorOptions& options) {
  nlohmann::json j;
  j["format"] = "rackscan.sim_frame_truth.v1";
  j["vehicle_id"] = frame.vehicle_id;
  j["sequence"] = frame.sequence;
  j["stamp_s"] = frame.stamp_s;
  j["pose_frame"] = "map";
  j["true_pose"] = Pose2ToJson(frame.true_pose);
  j["localization_pose"] = Pose2ToJson(frame.localization_pose);
  j["speed_mps"] = frame.speed_mps;
  j["steering_rad"] = frame.steering_rad;
  j["blocked"] = frame.blocked;
  if (frame.has_image) {
    j["camera"] = {{"width", frame.camera.width},
                   {"height", frame.camera.height},
                   {"fx", frame.camera.fx},
                   {"fy", frame.camera.fy},
                   {"cx", frame.camera.cx},
                   {"cy", frame.camera.cy},
                   {"optical_frame", "opencv"},
                   {"base_from_camera", RigidToJson(frame.base_from_camera)},
                   {"world_from_camera", RigidToJson(frame.camera.world_from_camera)}};
    nlohmann::json boxes = nlohmann::json::array();
    for (size_t i = 0; i < frame.truth.visible_boxes.size(); ++i) {
      const VisibleBox& b = frame.truth.visible_boxes[i];
      boxes.push_back({{"id", b.box_id},
                       {"location_code", frame.truth.visible_box_location_codes[i]},
                       {"bbox_px", {b.x_min, b.y_min, b.x_max, b.y_max}},
                       {"visible_fraction", b.visible_fraction},
                       {"visible_pixels", b.visible_pixels}});
    }
    j["visible_boxes"] = boxes;
  }
  if (frame.has_lidar) {
    nlohmann::json sensors = nlohmann::json::array();
    for (const LidarSpec& s : options.lidar.sensors) {
      sensors.push_back({{"name", s.name}, {"layers", s.layers}, {"columns", s.columns},
                         {"vertical_fov_deg", s.vertical_fov_deg}, {"max_range_m", s.max_range_m},
                         {"base_from_sensor", RigidToJson(s.base_from_sensor())}});
    }
    j["lidar"] = {{"frame", frame.lidar.frame}, {"points", frame.lidar.size()}, {"sensors", sensors}};
  }
  nlohmann::json vehicles = nlohmann::json::array();
  for (const VehicleState& v : frame.truth.vehicles) vehicles.push_back(VehicleStateToJson(v));
  j["vehicles"] = vehicles;
  return j;
}

}  // namespace rackscan::sim
