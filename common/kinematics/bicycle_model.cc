#include "common/kinematics/bicycle_model.h"

#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::kinematics {
namespace {

// Below this |k * s| the arc is integrated with its Taylor expansion to avoid 0/0.
constexpr double kSmallTurnAngleRad = 1e-9;

struct ActionEntry {
  const char* name;
  double speed_mps;
  double steering_rad;
};

constexpr std::array<ActionEntry, kNumDiscreteActions> kActions = {{
    {"forward_straight", kSlowSpeedMps, 0.0},
    {"forward_left_small", kSlowSpeedMps, kSteeringSmallRad},
    {"forward_left_medium", kSlowSpeedMps, kSteeringMediumRad},
    {"forward_left_large", kSlowSpeedMps, kSteeringLargeRad},
    {"forward_right_small", kSlowSpeedMps, -kSteeringSmallRad},
    {"forward_right_medium", kSlowSpeedMps, -kSteeringMediumRad},
    {"forward_right_large", kSlowSpeedMps, -kSteeringLargeRad},
    {"backward_straight", -kSlowSpeedMps, 0.0},
    {"backward_left_small", -kSlowSpeedMps, kSteeringSmallRad},
    {"backward_left_medium", -kSlowSpeedMps, kSteeringMediumRad},
    {"backward_left_large", -kSlowSpeedMps, kSteeringLargeRad},
    {"backward_right_small", -kSlowSpeedMps, -kSteeringSmallRad},
    {"backward_right_medium", -kSlowSpeedMps, -kSteeringMediumRad},
    {"backward_right_large", -kSlowSpeedMps, -kSteeringLargeRad},
    {"forward_straight_fast", kFastSpeedMps, 0.0},
}};

}  // namespace

absl::StatusOr<DriveCommand> CommandForAction(int action_index) {
  if (action_index < 0 || action_index >= kNumDiscreteActions) {
    return absl::InvalidArgumentError(absl::StrCat("discrete action index ", action_index,
                                                   " is outside [0, ", kNumDiscreteActions, ")"));
  }
  const ActionEntry& entry = kActions[static_cast<size_t>(action_index)];
  return DriveCommand{entry.speed_mps, entry.steering_rad};
}

std::string ActionName(int action_index) {
  if (action_index < 0 || action_index >= kNumDiscreteActions) return "invalid";
  return kActions[static_cast<size_t>(action_index)].name;
}

absl::StatusOr<BicycleModel> BicycleModel::Create(const BicycleModelParams& params) {
  if (!std::isfinite(params.wheelbase_m) || params.wheelbase_m <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("wheelbase_m must be > 0, got ", params.wheelbase_m));
  }
  if (!std::isfinite(params.steering_offset_m) || params.steering_offset_m < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("steering_offset_m must be >= 0, got ", params.steering_offset_m));
  }
  const double singular_steering_rad =
      params.steering_offset_m > 0.0 ? std::atan(params.wheelbase_m / params.steering_offset_m) : M_PI_2;
  if (!std::isfinite(params.max_steering_rad) || params.max_steering_rad < 0.0 ||
      params.max_steering_rad >= singular_steering_rad) {
    return absl::InvalidArgumentError(absl::StrCat("max_steering_rad must be in [0, ", singular_steering_rad,
                                                   ") so that l - a tan(d) > 0, got ",
                                                   params.max_steering_rad));
  }
  if (!std::isfinite(params.max_speed_mps) || params.max_speed_mps <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("max_speed_mps must be > 0, got ", params.max_speed_mps));
  }
  return BicycleModel(params);
}

absl::Status BicycleModel::ValidateCommand(const DriveCommand& command) const {
  if (!std::isfinite(command.speed_mps) || std::abs(command.speed_mps) > params_.max_speed_mps) {
    return absl::InvalidArgumentError(absl::StrCat("speed_mps must be finite with |V| <= ",
                                                   params_.max_speed_mps, ", got ", command.speed_mps));
  }
  if (!std::isfinite(command.steering_rad) || std::abs(command.steering_rad) > params_.max_steering_rad + 1e-12) {
    return absl::InvalidArgumentError(absl::StrCat("steering_rad must be finite with |d| <= ",
                                                   params_.max_steering_rad, ", got ", command.steering_rad));
  }
  return absl::OkStatus();
}

double BicycleModel::Curvature(double steering_rad) const {
  const double tan_d = std::tan(steering_rad);
  return tan_d / (params_.wheelbase_m - params_.steering_offset_m * tan_d);
}

double BicycleModel::YawRate(const DriveCommand& command) const {
  return command.speed_mps * Curvature(command.steering_rad);
}

double BicycleModel::TurningRadius(double steering_rad) const {
  const double k = Curvature(steering_rad);
  if (k == 0.0) return std::numeric_limits<double>::infinity();
  return std::abs(1.0 / k);
}

double BicycleModel::SteeringForCurvature(double curvature_per_m) const {
  // k = tan d / (l - a tan d)  =>  tan d = k l / (1 + k a).
  return std::atan(curvature_per_m * params_.wheelbase_m / (1.0 + curvature_per_m * params_.steering_offset_m));
}

absl::StatusOr<Pose2> BicycleModel::Integrate(const Pose2& pose, const DriveCommand& command,
                                              double duration_s) const {
  if (!std::isfinite(duration_s) || duration_s < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("duration_s must be finite and >= 0, got ", duration_s));
  }
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.yaw_rad)) {
    return absl::InvalidArgumentError("pose has a non-finite component");
  }
  if (absl::Status status = ValidateCommand(command); !status.ok()) return status;
  return IntegrateUnchecked(pose, command, duration_s);
}

Pose2 BicycleModel::IntegrateUnchecked(const Pose2& pose, const DriveCommand& command, double duration_s) const {
  const double arc_length_m = command.speed_mps * duration_s;  // signed
  const double k = Curvature(command.steering_rad);
  const double turn_rad = k * arc_length_m;
  const double c0 = std::cos(pose.yaw_rad);
  const double s0 = std::sin(pose.yaw_rad);
  double dx_m = 0.0;
  double dy_m = 0.0;
  if (std::abs(turn_rad) < kSmallTurnAngleRad) {
    // Straight line (second-order term keeps continuity with the arc formula).
    dx_m = arc_length_m * (c0 - 0.5 * turn_rad * s0);
    dy_m = arc_length_m * (s0 + 0.5 * turn_rad * c0);
  } else {
    const double yaw1 = pose.yaw_rad + turn_rad;
    dx_m = (std::sin(yaw1) - s0) / k;
    dy_m = (c0 - std::cos(yaw1)) / k;
  }
  return Pose2{pose.x_m + dx_m, pose.y_m + dy_m, WrapAngleRad(pose.yaw_rad + turn_rad)};
}

}  // namespace rackscan::kinematics
