#ifndef RACKSCAN_SERVICES_NAVIGATION_SAFETY_MONITOR_H_
#define RACKSCAN_SERVICES_NAVIGATION_SAFETY_MONITOR_H_

// The last word on every command: slows down and stops for obstacles (lidar points) and for dynamic vehicles
// (from vehicle detection) inside a stopping envelope that grows with speed:
//   envelope(v) = margin + v * reaction_time + v^2 / (2 * deceleration)
// The clearance is the distance the vehicle could travel along the arc of the commanded action (the shared
// bicycle model: straight, or the action's turning circle, forwards or backwards) before its body, widened by
// the lateral margin on each side, would touch the obstacle. A turn is checked along the path it sweeps: the
// body's outer front corner swings wide, which a straight corridor would miss.
// Clearance inside the envelope of the commanded speed: STOP. Inside the slow-down distance (slow_factor x
// envelope): the command is replaced by the slow action with the same steering. Dynamic vehicles are checked
// at their position now and predicted over the prediction horizon.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"

#include "common/geometry.h"
#include "common/kinematics/bicycle_model.h"

namespace rackscan::navigation {

struct SafetyOptions {
  double body_front_m = 1.4;   // base_link to the front bumper
  double body_rear_m = 0.6;    // base_link to the rear bumper
  double body_half_width_m = 0.5;
  double lateral_margin_m = 0.25;
  double stop_margin_m = 0.35;
  double reaction_time_s = 0.3;
  double deceleration_mps2 = 0.8;
  double slow_factor = 2.0;
  double prediction_horizon_s = 2.0;
  // An obstacle point is the top of its cell's column of returns (ThinObstaclePoints, obstacle_memory.h: the
  // highest return of a 0.1 m cell within the obstacle band); it counts when that top reaches this height,
  // metres (base_link z). A column is not dropped for its top being high: a wall's top point sits at the band's
  // upper edge while the wall stands from the floor. Until 2026-12-25 points above 2.2 m were dropped, and with
  // the band reaching 2.3 m every wall, rack and column taller than that was invisible to the check (found in
  // review: a manual move drove into a 5 m wall).
  double min_height_m = 0.1;
};

struct DynamicVehicleEstimate {
  Eigen::Vector2d position_world = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_world = Eigen::Vector2d::Zero();
  double length_m = 2.0;
  double width_m = 1.0;
  // No longer reported, kept where it stopped (stopped_vehicle_memory.h).
  bool held = false;
};

// A reported vehicle as the check takes it. INVALID_ARGUMENT for a position or velocity that is not finite:
// every comparison with it would be false and the check would pass the vehicle by. A size not given (0),
// negative or not finite keeps the default body, since a point would let the AGV drive into its side.
absl::StatusOr<DynamicVehicleEstimate> MakeDynamicVehicleEstimate(const Eigen::Vector2d& position_world,
                                                                  const Eigen::Vector2d& velocity_world,
                                                                  double length_m, double width_m);

enum class SafetyVerdict { kClear, kSlow, kStop };

struct SafetyDecision {
  SafetyVerdict verdict = SafetyVerdict::kClear;
  int action = -1;  // the action to apply (-1 = stop)
  std::string reason;  // empty when clear
};

class SafetyMonitor {
 public:
  SafetyMonitor(SafetyOptions options, kinematics::BicycleModel model);

  // The stopping envelope at speed |v|, metres.
  double EnvelopeM(double speed_mps) const;

  // Checks a proposed action (-1 = stop) against obstacle points in base_link and dynamic vehicles in the world.
  SafetyDecision Check(int action, const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& obstacles_vehicle,
                       const std::vector<DynamicVehicleEstimate>& vehicles) const;
  // Per discrete action, whether Check lets it through (possibly slowed) rather than stopping the vehicle.
  std::array<bool, kinematics::kNumDiscreteActions> AllowedActions(
      const Pose2& world_from_vehicle, const std::vector<Eigen::Vector3f>& obstacles_vehicle,
      const std::vector<DynamicVehicleEstimate>& vehicles) const;

 private:
  // Path length along the command's arc, up to horizon_m, before the widened body touches an obstacle point or
  // a dynamic vehicle (now or predicted), metres; +inf when nothing is touched within horizon_m.
  double ClearanceM(const kinematics::DriveCommand& command, double horizon_m, const Pose2& world_from_vehicle,
                    const std::vector<Eigen::Vector3f>& obstacles_vehicle,
                    const std::vector<DynamicVehicleEstimate>& vehicles, std::string* what) const;

  SafetyOptions options_;
  kinematics::BicycleModel model_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_SAFETY_MONITOR_H_
