#include "services/navigation/vehicle_controller.h"

#include <array>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "common/kinematics/bicycle_model.h"
#include "common/logging.h"

namespace rackscan::navigation {

ObstacleMemoryOptions ObstacleOptionsFor(const VehicleControllerOptions& options) {
  ObstacleMemoryOptions memory = options.obstacle_memory;
  memory.min_height_m = options.ego.obstacle_min_height_m;
  memory.max_height_m = options.ego.obstacle_max_height_m;
  return memory;
}

absl::Status ValidateVehicleControllerOptions(const VehicleControllerOptions& options) {
  if (absl::Status valid = ValidateObstacleMemoryOptions(ObstacleOptionsFor(options)); !valid.ok()) return valid;
  if (!(options.vehicle_report_timeout_s > 0.0) || !(options.max_move_hold_s > 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat("vehicle_report_timeout_s and max_move_hold_s must be > 0 s; got ",
                                                   options.vehicle_report_timeout_s, " and ", options.max_move_hold_s));
  }
  return ValidateStoppedVehicleMemoryOptions(options.stopped_vehicles);
}

const char* ModeName(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return "IDLE";
    case Mode::kManual: return "MANUAL";
    case Mode::kExplore: return "EXPLORE";
    case Mode::kStopped: return "STOPPED";
  }
  return "UNKNOWN";
}

VehicleController::VehicleController(std::string vehicle_id, VehicleControllerOptions options,
                                     const MovePlanner* planner, const SafetyMonitor* safety,
                                     std::unique_ptr<ExplorationPolicy> policy)
    : vehicle_id_(std::move(vehicle_id)),
      options_(options),
      planner_(planner),
      safety_(safety),
      policy_(std::move(policy)),
      obstacle_memory_(ObstacleOptionsFor(options_)),
      stopped_vehicles_(options_.stopped_vehicles) {}

void VehicleController::SetMode(Mode mode) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (mode != Mode::kManual) queued_actions_.clear();
  if (mode == Mode::kExplore && mode_ != Mode::kExplore && policy_) policy_->Reset();
  explore_action_ = -1;
  if (mode != Mode::kStopped) stop_source_.clear();
  mode_ = mode;
}

absl::StatusOr<std::vector<int>> VehicleController::Move(const MoveRequestSpec& request) {
  absl::StatusOr<std::vector<int>> actions = planner_->Plan(request);
  if (!actions.ok()) return actions.status();
  std::lock_guard<std::mutex> lock(mutex_);
  // The latest move wins: one queued behind a held-up move could not back the vehicle out.
  queued_actions_.assign(actions->begin(), actions->end());
  move_held_since_s_ = -1.0;
  mode_ = Mode::kManual;
  stop_source_.clear();
  return actions;
}

void VehicleController::Stop(const std::string& source) {
  std::lock_guard<std::mutex> lock(mutex_);
  mode_ = Mode::kStopped;
  queued_actions_.clear();
  stop_source_ = source;
  pending_stop_source_ = source;
}

void VehicleController::UpdateSensing(const Pose2& world_from_vehicle, std::vector<Eigen::Vector3f> obstacles_vehicle,
                                      double speed_mps, double now_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  pose_ = world_from_vehicle;
  have_pose_ = true;
  speed_mps_ = speed_mps;
  sensing_stamp_s_ = now_s;
  if (options_.remember_obstacles) {
    obstacle_memory_.Integrate(pose_, obstacles_vehicle);
    obstacles_vehicle_ = obstacle_memory_.PointsInVehicleFrame(pose_);
  } else {
    obstacles_vehicle_ = std::move(obstacles_vehicle);
  }
  const Eigen::Vector2d position(pose_.x_m, pose_.y_m);
  if (trajectory_.empty() || (trajectory_.back() - position).norm() >= options_.trajectory_spacing_m) {
    trajectory_.push_back(position);
    while (static_cast<int>(trajectory_.size()) > options_.trajectory_length) trajectory_.pop_front();
  }
}

void VehicleController::UpdateDynamicVehicles(const std::vector<DynamicVehicleEstimate>& vehicles, double now_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  vehicles_ = stopped_vehicles_.Update(vehicles, now_s);
  vehicles_stamp_s_ = now_s;
}

void VehicleController::UpdateExploreAreas(std::vector<Cuboid> areas) {
  std::lock_guard<std::mutex> lock(mutex_);
  explore_areas_ = std::move(areas);
}

EgoImage VehicleController::BuildEgoImage() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return BuildEgoImageLocked();
}

EgoImage VehicleController::BuildEgoImageLocked() const {
  EgoImage ego(options_.ego, pose_);
  int row = 0;
  int column = 0;
  for (const Eigen::Vector3f& point : obstacles_vehicle_) {
    if (point.z() < options_.ego.obstacle_min_height_m || point.z() > options_.ego.obstacle_max_height_m) continue;
    if (ego.VehicleToPixel(Eigen::Vector2d(point.x(), point.y()), &row, &column)) {
      ego.Set(EgoImage::kObstacles, row, column);
    }
  }
  for (const Cuboid& area : explore_areas_) {
    ego.DrawWorldRectangle(EgoImage::kExploreAreas, area.center_m.head<2>(), std::max(area.size_m.x(), 0.25),
                           std::max(area.size_m.y(), 0.25), area.yaw_rad);
  }
  ego.DrawWorldPolyline(EgoImage::kTrajectory, std::vector<Eigen::Vector2d>(trajectory_.begin(), trajectory_.end()));
  return ego;
}

ControlOutput VehicleController::Tick(double now_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  ControlOutput output;
  output.mode = mode_;
  int proposed = -1;
  const bool sensing_fresh = have_pose_ && now_s - sensing_stamp_s_ <= options_.sensing_timeout_s;
  if (!vehicles_.empty() && now_s - vehicles_stamp_s_ > options_.vehicle_report_timeout_s) {
    vehicles_ = stopped_vehicles_.Update({}, now_s);
    vehicles_stamp_s_ = now_s;
  }
  if (pending_stop_source_.has_value()) {
    // The stop goes out once before anything that came after it; a later move starts at the next Tick.
    output.safety_reason = "stopped by " + *pending_stop_source_;
    pending_stop_source_.reset();
    last_output_ = output;
    return output;
  }
  switch (mode_) {
    case Mode::kIdle:
    case Mode::kStopped:
      break;
    case Mode::kManual:
      // Taken off the queue below, once it is sent: a move held up by stale sensing or the safety monitor
      // waits and then goes its whole distance.
      if (!queued_actions_.empty()) proposed = queued_actions_.front();
      break;
    case Mode::kExplore:
      if (sensing_fresh && policy_) {
        // Holding needs the monitor's verdict on the held action only; a new choice needs it on all 15.
        const bool hold = explore_action_ >= 0 &&
                          now_s - explore_action_stamp_s_ < options_.policy_decision_period_s &&
                          safety_->Check(explore_action_, pose_, obstacles_vehicle_, vehicles_).action >= 0;
        if (hold) {
          proposed = explore_action_;
          break;
        }
        const std::array<bool, kinematics::kNumDiscreteActions> safety_allowed =
            safety_->AllowedActions(pose_, obstacles_vehicle_, vehicles_);
        const EgoImage ego = BuildEgoImageLocked();
        ExplorationInput input;
        input.ego = &ego;
        input.pose = pose_;
        input.speed_mps = speed_mps_;
        input.stamp_s = now_s;
        input.safety_allowed = &safety_allowed;
        absl::StatusOr<int> action = policy_->ChooseAction(input);
        if (action.ok()) {
          proposed = *action;
          explore_action_ = *action;
          explore_action_stamp_s_ = now_s;
        } else {
          explore_action_ = -1;
          static EveryNthEvent policy_failures(100);
          if (uint64_t n = 0; policy_failures.Count(&n)) {
            spdlog::warn("{}: exploration policy failed ({} times so far): {}", vehicle_id_, n,
                         action.status().ToString());
          }
        }
      }
      break;
  }
  if (proposed >= 0 && !sensing_fresh) {
    output.safety_reason = "stopped: no fresh lidar and pose from sensing";
    proposed = -1;
  }
  if (proposed >= 0) {
    const SafetyDecision decision = safety_->Check(proposed, pose_, obstacles_vehicle_, vehicles_);
    proposed = decision.action;
    output.safety_reason = decision.reason;
  }
  if (mode_ == Mode::kManual && !queued_actions_.empty()) {
    if (proposed >= 0) {
      queued_actions_.pop_front();
      move_held_since_s_ = -1.0;
    } else if (move_held_since_s_ < 0.0) {
      move_held_since_s_ = now_s;
    } else if (now_s - move_held_since_s_ > options_.max_move_hold_s) {
      queued_actions_.clear();
      move_held_since_s_ = -1.0;
      output.safety_reason = absl::StrCat("move given up after ", options_.max_move_hold_s, " s held up: ",
                                          output.safety_reason);
    }
  }
  output.action = proposed;
  if (proposed >= 0) {
    const absl::StatusOr<kinematics::DriveCommand> command = kinematics::CommandForAction(proposed);
    if (command.ok()) {
      output.speed_mps = command->speed_mps;
      output.steering_rad = command->steering_rad;
    }
  }
  last_output_ = output;
  return output;
}

Mode VehicleController::mode() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return mode_;
}

size_t VehicleController::dynamic_vehicle_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return vehicles_.size();
}

size_t VehicleController::explore_area_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return explore_areas_.size();
}

Pose2 VehicleController::pose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pose_;
}

ControlOutput VehicleController::last_output() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_output_;
}

std::string VehicleController::stop_source() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stop_source_;
}

}  // namespace rackscan::navigation
