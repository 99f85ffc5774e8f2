#ifndef RACKSCAN_COMMON_KINEMATICS_BICYCLE_MODEL_H_
#define RACKSCAN_COMMON_KINEMATICS_BICYCLE_MODEL_H_

// The kinematic bicycle model of the AGV forklift (papers/multimodal_agv_warehouse_inventory.txt, section
// "AGV forklift platform"), and the 15 discrete actions of the navigation policy. This is THE kinematics of
// the project: the simulator and navigation's training environment both integrate with it.
//
//   x'  = V cos(th)
//   y'  = V sin(th)
//   th' = V tan(d) / (l - a tan(d))
//
// (x, y, th) is the pose of the vehicle reference point (the vehicle frame "base_link" origin, on the floor)
// in the world frame; V is the signed forward speed in m/s (negative = backwards); d is the steering angle
// in radians (positive = turn left, counter-clockwise, when driving forwards). For a constant command the
// path is a circular arc of curvature k = tan(d) / (l - a tan(d)), i.e. of radius (l - a tan(d)) / tan(d),
// which Integrate() follows exactly (closed form, no discretisation error).

#include <array>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry.h"

namespace rackscan::kinematics {

// Geometry of the vehicle, in metres. Defaults are the paper's AGV: l = 1.5 m, a = 0.15 m.
struct BicycleModelParams {
  double wheelbase_m = 1.5;          // l
  double steering_offset_m = 0.15;   // a
  double max_steering_rad = 0.6;     // |d| above this is rejected (the largest discrete angle)
  double max_speed_mps = 1.0;        // |V| above this is rejected
};

// One command held constant over an interval.
struct DriveCommand {
  double speed_mps = 0.0;     // signed forward speed V
  double steering_rad = 0.0;  // d, positive turns left when driving forwards
};

// The discrete steering angles of the policy's actions, in radians (left positive).
inline constexpr double kSteeringSmallRad = 0.15;   // about 8.6 deg: radius 9.8 m
inline constexpr double kSteeringMediumRad = 0.35;  // about 20 deg: radius 3.98 m
inline constexpr double kSteeringLargeRad = 0.6;    // about 34 deg: radius 2.04 m
// The speeds of the discrete actions, in m/s.
inline constexpr double kSlowSpeedMps = 0.3;
inline constexpr double kFastSpeedMps = 0.5;

// The 15 discrete actions. Indices 0..6 drive forwards at kSlowSpeedMps, 7..13 the same steering angles
// backwards at -kSlowSpeedMps, 14 drives straight forwards at kFastSpeedMps. Within each group of 7:
// straight, left small/medium/large, right small/medium/large.
inline constexpr int kNumDiscreteActions = 15;
enum class DiscreteAction : int {
  kForwardStraight = 0,
  kForwardLeftSmall = 1,
  kForwardLeftMedium = 2,
  kForwardLeftLarge = 3,
  kForwardRightSmall = 4,
  kForwardRightMedium = 5,
  kForwardRightLarge = 6,
  kBackwardStraight = 7,
  kBackwardLeftSmall = 8,
  kBackwardLeftMedium = 9,
  kBackwardLeftLarge = 10,
  kBackwardRightSmall = 11,
  kBackwardRightMedium = 12,
  kBackwardRightLarge = 13,
  kForwardStraightFast = 14,
};

// The command of a discrete action index in [0, kNumDiscreteActions); INVALID_ARGUMENT otherwise.
absl::StatusOr<DriveCommand> CommandForAction(int action_index);
// A short stable name such as "forward_left_medium", for logs and JSON; "invalid" for a bad index.
std::string ActionName(int action_index);

class BicycleModel {
 public:
  // INVALID_ARGUMENT unless wheelbase > 0, offset >= 0, 0 <= max steering < atan(l / a) (so that the
  // denominator l - a tan(d) stays positive) and max speed > 0.
  static absl::StatusOr<BicycleModel> Create(const BicycleModelParams& params);

  const BicycleModelParams& params() const { return params_; }

  // INVALID_ARGUMENT when a value is not finite or exceeds the limits of params().
  absl::Status ValidateCommand(const DriveCommand& command) const;

  // Path curvature k = th' / V in 1/m (positive = left) for a steering angle.
  double Curvature(double steering_rad) const;
  // Yaw rate th' in rad/s.
  double YawRate(const DriveCommand& command) const;
  // Turning radius |1 / k| in metres; +infinity for straight driving.
  double TurningRadius(double steering_rad) const;
  // The steering angle that yields curvature k (inverse of Curvature), not clamped to the limits.
  double SteeringForCurvature(double curvature_per_m) const;

  // The pose after holding `command` for duration_s >= 0 seconds starting at `pose`, along the exact arc.
  // INVALID_ARGUMENT for a bad command or a negative / non-finite duration.
  absl::StatusOr<Pose2> Integrate(const Pose2& pose, const DriveCommand& command, double duration_s) const;

  // The same without validation, for hot loops that validated the command once.
  Pose2 IntegrateUnchecked(const Pose2& pose, const DriveCommand& command, double duration_s) const;

 private:
  explicit BicycleModel(const BicycleModelParams& params) : params_(params) {}
  BicycleModelParams params_;
};

}  // namespace rackscan::kinematics

#endif  // RACKSCAN_COMMON_KINEMATICS_BICYCLE_MODEL_H_
