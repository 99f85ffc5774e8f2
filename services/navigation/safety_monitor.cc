#include "services/navigation/safety_monitor.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"

namespace rackscan::navigation {
namespace {

constexpr int kPredictionSteps = 4;
// Resolution of the swept path, metres of path length.
constexpr double kPathStepM = 0.02;

}  // namespace

SafetyMonitor::SafetyMonitor(SafetyOptions options, kinematics::BicycleModel model)
    : options_(options), model_(model) {}

double SafetyMonitor::EnvelopeM(double speed_mps) const {
  const double v = std::fabs(speed_mps);
  return options_.stop_margin_m + v * options_.reaction_time_s + v * v / (2.0 * options_.deceleration_mps2);
}

double SafetyMonitor::ClearanceM(const kinematics::DriveCommand& command, double horizon_m,
                                 const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& obstacles_vehicle,
                                 const std::vector<DynamicVehicleEstimate>& vehicles, std::string* what) const {
  const double half_width = options_.body_half_width_m + options_.lateral_margin_m;
  const double front = options_.body_front_m;
  const double rear = options_.body_rear_m;
  // The poses along the path, as transforms from the vehicle frame now into the frame of each pose.
  const double speed = std::max(std::fabs(command.speed_mps), 1e-3);
  const int steps = static_cast<int>(std::ceil(horizon_m / kPathStepM));
  std::vector<Eigen::Vector2d> translation(steps + 1);
  std::vector<double> cos_yaw(steps + 1);
  std::vector<double> sin_yaw(steps + 1);
  for (int k = 0; k <= steps; ++k) {
    const Pose2 pose = model_.IntegrateUnchecked(Pose2{}, command, k * kPathStepM / speed);
    translation[k] = Eigen::Vector2d(pose.x_m, pose.y_m);
    cos_yaw[k] = std::cos(pose.yaw_rad);
    sin_yaw[k] = std::sin(pose.yaw_rad);
  }
  // The distance from a point (vehicle frame now) to the widened body at path pose k; 0 inside.
  auto distance_to_body = [&](const Eigen::Vector2d& point, int k) {
    const Eigen::Vector2d d = point - translation[k];
    const double x = cos_yaw[k] * d.x() + sin_yaw[k] * d.y();
    const double y = -sin_yaw[k] * d.x() + cos_yaw[k] * d.y();
    const double dx = std::max({-rear - x, 0.0, x - front});
    const double dy = std::max(std::fabs(y) - half_width, 0.0);
    return std::hypot(dx, dy);
  };
  const double reach_m = horizon_m + std::hypot(std::max(front, rear), half_width);
  double nearest = std::numeric_limits<double>::infinity();
  auto sweep = [&](const Eigen::Vector2d& point, double radius_m, const char* kind) {
    if (point.norm() > reach_m + radius_m) return;
    for (int k = 0; k <= steps; ++k) {
      // Path length to the last pose before pose k: the contact at pose k lies within one step after it.
      const double free_m = std::max(0, k - 1) * kPathStepM;
      if (free_m >= nearest) return;
      if (distance_to_body(point, k) <= radius_m) {
        nearest = free_m;
        *what = kind;
        return;
      }
    }
  };
  for (const Eigen::Vector3f& point : obstacles_vehicle) {
    if (point.z() < options_.min_height_m) continue;
    sweep(Eigen::Vector2d(point.x(), point.y()), 0.0, "an obstacle");
  }
  const Pose2 vehicle_from_world = world_from_vehicle.Inverse();
  for (const DynamicVehicleEstimate& vehicle : vehicles) {
    // The other vehicle as its bounding circle, now and at its predicted positions.
    const double radius = 0.5 * std::hypot(vehicle.length_m, vehicle.width_m);
    for (int j = 0; j <= kPredictionSteps; ++j) {
      const double t = options_.prediction_horizon_s * j / kPredictionSteps;
      sweep(vehicle_from_world.Apply(vehicle.position_world + vehicle.velocity_world * t), radius,
            vehicle.held ? "a stopped vehicle" : "a moving vehicle");
    }
  }
  return nearest;
}

SafetyDecision SafetyMonitor::Check(int action, const Pose2& world_from_vehicle,
                                    const std::vector<Eigen::Vector3f>& obstacles_vehicle,
                                    const std::vector<DynamicVehicleEstimate>& vehicles) const {
  SafetyDecision decision;
  decision.action = action;
  if (action < 0) return decision;
  const absl::StatusOr<kinematics::DriveCommand> command = kinematics::CommandForAction(action);
  if (!command.ok()) {
    decision.verdict = SafetyVerdict::kStop;
    decision.action = -1;
    decision.reason = "invalid action";
    return decision;
  }
  const bool forward = command->speed_mps >= 0;
  const double envelope = EnvelopeM(command->speed_mps);
  std::string what;
  const double clearance = ClearanceM(*command, std::max(1.0, options_.slow_factor) * envelope + kPathStepM,
                                      world_from_vehicle, obstacles_vehicle, vehicles, &what);
  if (clearance <= envelope) {
    decision.verdict = SafetyVerdict::kStop;
    decision.action = -1;
    decision.reason = absl::StrFormat("stopped: %s %.2f m %s, inside the %.2f m stopping envelope", what, clearance,
                                      forward ? "ahead" : "behind", envelope);
    return decision;
  }
  if (action == static_cast<int>(kinematics::DiscreteAction::kForwardStraightFast) &&
      clearance <= options_.slow_factor * envelope) {
    decision.verdict = SafetyVerdict::kSlow;
    decision.action = static_cast<int>(kinematics::DiscreteAction::kForwardStraight);
    decision.reason = absl::StrFormat("slowed: %s %.2f m ahead", what, clearance);
  }
  return decision;
}

std::array<bool, kinematics::kNumDiscreteActions> SafetyMonitor::AllowedActions(
    const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& obstacles_vehicle,
    const std::vector<DynamicVehicleEstimate>& vehicles) const {
  std::array<bool, kinematics::kNumDiscreteActions> allowed{};
  for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
    allowed[action] = Check(action, world_from_vehicle, obstacles_vehicle, vehicles).action >= 0;
  }
  return allowed;
}

absl::StatusOr<DynamicVehicleEstimate> MakeDynamicVehicleEstimate(const Eigen::Vector2d& position_world,
                                                                  const Eigen::Vector2d& velocity_world,
                                                                  double length_m, double width_m) {
  if (!position_world.allFinite() || !velocity_world.allFinite()) {
    return absl::InvalidArgumentError("a vehicle with a non-finite position or velocity");
  }
  DynamicVehicleEstimate estimate;
  estimate.position_world = position_world;
  estimate.velocity_world = velocity_world;
  const auto usable = [](double side_m) { return std::isfinite(side_m) && side_m > 0.0; };
  if (usable(length_m)) estimate.length_m = length_m;
  if (usable(width_m)) estimate.width_m = width_m;
  return estimate;
}

}  // namespace rackscan::navigation
