#include "services/navigation/sim_exploration.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/kinematics/bicycle_model.h"
#include "services/inventory_mapping/map/rack_face_coverage.h"
#include "services/navigation/move_planner.h"
#include "services/navigation/obstacle_memory.h"
#include "services/navigation/safety_monitor.h"
#include "services/navigation/vehicle_controller.h"
#include "services/simulator/simulator.h"

namespace rackscan::navigation {
namespace {

constexpr char kAgvId[] = "agv-1";

depth::PinholeIntrinsics IntrinsicsOf(const sim::PinholeCamera& camera) {
  return depth::PinholeIntrinsics{camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height};
}

VehicleControllerOptions ControllerOptionsFor(const SimNavigatorOptions& options) {
  VehicleControllerOptions controller;
  controller.remember_obstacles = options.remember_obstacles;
  return controller;
}

}  // namespace

absl::StatusOr<std::unique_ptr<SimAgvNavigator>> SimAgvNavigator::Create(const std::string& agv_id,
                                                                          const ExplorationPolicyOptions& policy_options,
                                                                          const SimNavigatorOptions& options) {
  if (!(options.control_period_s > 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat("control_period_s must be > 0, got ", options.control_period_s));
  }
  if (absl::Status valid = ValidateVehicleControllerOptions(ControllerOptionsFor(options)); !valid.ok()) return valid;
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(policy_options);
  if (!policy.ok()) return policy.status();
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(kinematics::BicycleModelParams());
  if (!model.ok()) return model.status();
  std::unique_ptr<vehicle_detection::VehicleDetector> vehicle_detector;
  if (options.dynamic_vehicles == DynamicVehicleSource::kDetector) {
    vehicle_detection::DetectorOptions detector_options = vehicle_detection::WarehouseForkliftOptions();
    for (const Cuboid& rack : options.rack_footprints) {
      detector_options.keep_out_zones.push_back(vehicle_detection::KeepOutZone{
          Pose2{rack.center_m.x(), rack.center_m.y(), rack.yaw_rad}, rack.size_m.x(), rack.size_m.y()});
    }
    absl::StatusOr<std::unique_ptr<vehicle_detection::VehicleDetector>> created =
        vehicle_detection::VehicleDetector::Create(detector_options);
    if (!created.ok()) return created.status();
    vehicle_detector = std::move(*created);
  }
  return std::unique_ptr<SimAgvNavigator>(
      new SimAgvNavigator(agv_id, options, *model, std::move(*policy), std::move(vehicle_detector)));
}

SimAgvNavigator::SimAgvNavigator(std::string agv_id, const SimNavigatorOptions& options,
                                 kinematics::BicycleModel model, std::unique_ptr<ExplorationPolicy> policy,
                                 std::unique_ptr<vehicle_detection::VehicleDetector> vehicle_detector)
    : agv_id_(std::move(agv_id)),
      options_(options),
      planner_(MovePlannerOptions{options.control_period_s}, model),
      safety_(SafetyOptions(), model),
      thinning_(ObstacleOptionsFor(ControllerOptionsFor(options))),
      controller_(agv_id_, ControllerOptionsFor(options), &planner_, &safety_, std::move(policy)),
      vehicle_detector_(std::move(vehicle_detector)) {
  controller_.SetMode(Mode::kExplore);
}

absl::Status SimAgvNavigator::Feed(const sim::SensorFrame& frame) {
  if (frame.vehicle_id != agv_id_ || !frame.has_lidar) return absl::OkStatus();
  controller_.UpdateSensing(frame.localization_pose, ThinObstaclePoints(frame.lidar, thinning_), frame.speed_mps,
                            frame.stamp_s);
  std::vector<DynamicVehicleEstimate> vehicles;
  if (options_.dynamic_vehicles == DynamicVehicleSource::kDetector) {
    absl::StatusOr<vehicle_detection::DetectionResult> detected =
        vehicle_detector_->ProcessScan(frame.lidar, frame.localization_pose, frame.stamp_s);
    if (!detected.ok()) return detected.status();
    for (const vehicle_detection::DynamicVehicle& vehicle : detected->vehicles) {
      DynamicVehicleEstimate estimate;
      estimate.position_world = Eigen::Vector2d(vehicle.pose_map.x_m, vehicle.pose_map.y_m);
      estimate.velocity_world = vehicle.velocity_map_mps;
      estimate.length_m = vehicle.length_m;
      estimate.width_m = vehicle.width_m;
      vehicles.push_back(estimate);
    }
  } else if (options_.dynamic_vehicles == DynamicVehicleSource::kTruth) {
    for (const sim::VehicleState& state : frame.truth.vehicles) {
      DynamicVehicleEstimate estimate;
      estimate.position_world = Eigen::Vector2d(state.pose.x_m, state.pose.y_m);
      estimate.velocity_world = state.velocity_mps;
      estimate.length_m = state.size_m.x();
      estimate.width_m = state.size_m.y();
      vehicles.push_back(estimate);
    }
  } else {
    return absl::OkStatus();
  }
  controller_.UpdateDynamicVehicles(vehicles, frame.stamp_s);
  return absl::OkStatus();
}

void SimAgvNavigator::SetExploreAreas(std::vector<Cuboid> areas) { controller_.UpdateExploreAreas(std::move(areas)); }

absl::StatusOr<int> SimAgvNavigator::Command(sim::Simulator& world) {
  const ControlOutput output = controller_.Tick(world.time_s());
  const absl::Status commanded = output.action >= 0 ? world.SetAction(agv_id_, output.action)
                                                    : world.SetDriveCommand(agv_id_, kinematics::DriveCommand{});
  if (!commanded.ok()) return commanded;
  return output.action;
}

absl::StatusOr<ExplorationRunResult> RunSimExploration(const ExplorationPolicyOptions& policy_options, uint64_t seed,
                                                       const SimExplorationOptions& options) {
  if (!std::isfinite(options.minutes) || options.minutes <= 0.0 || !std::isfinite(options.sample_period_s) ||
      options.sample_period_s <= 0.0 || !(options.navigator.control_period_s > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("3D exploration run needs minutes, sample_period_s and control_period_s > 0, got ",
                     options.minutes, ", ", options.sample_period_s, " and ", options.navigator.control_period_s));
  }
  sim::SimulatorOptions sim_options;
  sim_options.seed = seed;
  sim_options.warehouse = options.warehouse;
  sim_options.num_agvs = 1;
  sim_options.camera_rate_hz = 0.0;  // coverage needs the camera's pose, not its image
  sim_options.lidar_rate_hz = 1.0 / options.navigator.control_period_s;
  absl::StatusOr<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(sim_options);
  if (!simulator.ok()) return simulator.status();
  sim::Simulator& world = **simulator;

  std::vector<Cuboid> rack_footprints;
  for (const sim::RackRow& rack : world.warehouse().racks) rack_footprints.push_back(rack.footprint);
  absl::StatusOr<mapping::RackFaceCoverage> coverage =
      mapping::RackFaceCoverage::Create(rack_footprints, mapping::FaceCoverageOptions{});
  if (!coverage.ok()) return coverage.status();

  SimNavigatorOptions navigator_options = options.navigator;
  navigator_options.rack_footprints = rack_footprints;
  absl::StatusOr<std::unique_ptr<SimAgvNavigator>> navigator =
      SimAgvNavigator::Create(kAgvId, policy_options, navigator_options);
  if (!navigator.ok()) return navigator.status();

  ExplorationRunResult result;
  result.warehouse_seed = seed;
  result.face_segments = coverage->segments();
  const double budget_s = options.minutes * 60.0;
  CoverageRecorder recorder(budget_s, options.sample_period_s, &result);
  auto observe_camera = [&]() -> absl::Status {
    absl::StatusOr<sim::PinholeCamera> camera = world.CameraFor(kAgvId);
    if (!camera.ok()) return camera.status();
    coverage->Observe(camera->world_from_camera, IntrinsicsOf(*camera));
    return absl::OkStatus();
  };
  absl::StatusOr<sim::SensorFrame> first = world.CaptureFrame(kAgvId);
  if (!first.ok()) return first.status();
  if (absl::Status s = (*navigator)->Feed(*first); !s.ok()) return s;
  if (absl::Status s = observe_camera(); !s.ok()) return s;
  recorder.Record(0.0, coverage->coverage());

  const int steps = std::max(1, static_cast<int>(std::round(budget_s / options.navigator.control_period_s)));
  double control_ms = 0.0;
  for (int step = 0; step < steps; ++step) {
    absl::StatusOr<sim::AgvState> state = world.agv_state(kAgvId);
    if (!state.ok()) return state.status();
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<int> action = (*navigator)->Command(world);
    control_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!action.ok()) return action.status();
    result.poses.push_back(state->pose);
    result.actions.push_back(*action);
    absl::StatusOr<std::vector<sim::SensorFrame>> frames = world.Step(options.navigator.control_period_s);
    if (!frames.ok()) return frames.status();
    for (const sim::SensorFrame& frame : *frames) {
      if (absl::Status s = (*navigator)->Feed(frame); !s.ok()) return s;
    }
    if (absl::Status s = observe_camera(); !s.ok()) return s;
    recorder.Record(world.time_s(), coverage->coverage());
  }
  recorder.Record(budget_s, coverage->coverage());
  absl::StatusOr<sim::AgvState> final_state = world.agv_state(kAgvId);
  if (!final_state.ok()) return final_state.status();
  result.collisions = static_cast<int>(final_state->collisions);
  for (const sim::CollisionEvent& event : world.collisions()) {
    if (event.agv_id != kAgvId) continue;
    result.contacts.push_back(
        {event.stamp_s, sim::CollisionTargetName(event.target), event.object_id, event.target_speed_mps});
  }
  result.final_coverage = coverage->coverage();
  result.steps = steps;
  result.policy_ms_per_step = control_ms / steps;
  return result;
}

}  // namespace rackscan::navigation
