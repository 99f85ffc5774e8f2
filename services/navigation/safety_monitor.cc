#include "services/navigation/safety_monitor.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"

namespace rackscan::navigation {
namespace {

constexpr int kPredictionSteps = 4;

}  // namespace

SafetyMonitor::SafetyMonitor(SafetyOptions options) : options_(options) {}

double SafetyMonitor::EnvelopeM(double speed_mps) const {
  const double v = std::fabs(speed_mps);
  return options_.stop_margin_m + v * options_.reaction_time_s + v * v / (2.0 * options_.deceleration_mps2);
}

double SafetyMonitor::ClearanceM(bool forward, const Pose2& world_from_vehicle,
                                 const std::vector<Eigen::Vector3f>& obstacles_vehicle,
                                 const std::vector<DynamicVehicleEstimate>& vehicles, std::string* what) const {
  const double half_corridor = options_.body_half_width_m + options_.lateral_margin_m;
  double nearest = std::numeric_limits<double>::infinity();
  auto consider = [&](double x, double y, const char* kind) {
    if (std::fabs(y) > half_corridor) return;
    const double gap = forward ? x - options_.body_front_m : -x - options_.body_rear_m;
    if (gap < -options_.body_rear_m - options_.body_front_m) return;  // behind the body entirely
    const double clearance = std::max(0.0, gap);
    if (clearance < nearest) {
      nearest = clearance;
      *what = kind;
    }
  };
  for (const Eigen::Vector3f& point : obstacles_vehicle) {
    if (point.z() < options_.min_height_m || point.z() > options_.max_height_m) continue;
    consider(point.x(), point.y(), "an obstacle");
  }
  const Pose2 vehicle_from_world = world_from_vehicle.Inverse();
  for (const DynamicVehicleEstimate& vehicle : vehicles) {
    const double reach = 0.5 * std::hypot(vehicle.length_m, vehicle.width_m);
    for (int k = 0; k <= kPredictionSteps; ++k) {
      const double t = options_.prediction_horizon_s * k / kPredictionSteps;
      const Eigen::Vector2d p = vehicle_from_world.Apply(vehicle.position_world + vehicle.velocity_world * t);
      // The other vehicle as its bounding circle: shrink the lateral test and the distance by its reach.
      if (std::fabs(p.y()) > half_corridor + reach) continue;
      const double x = forward ? p.x() - reach : p.x() + reach;
      consider(x, 0.0, "a moving vehicle");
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
  std::string what;
  const double clearance = ClearanceM(forward, world_from_vehicle, obstacles_vehicle, vehicles, &what);
  const double envelope = EnvelopeM(command->speed_mps);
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

}  // namespace rackscan::navigation
