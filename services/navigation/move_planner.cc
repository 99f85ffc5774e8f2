#include "services/navigation/move_planner.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::navigation {

MovePlanner::MovePlanner(MovePlannerOptions options, kinematics::BicycleModel model)
    : options_(options), model_(model) {}

absl::StatusOr<std::vector<int>> MovePlanner::Plan(const MoveRequestSpec& request) const {
  if (request.metres != 0.0 && !(request.metres > 0.0 && request.metres <= options_.max_metres)) {
    return absl::InvalidArgumentError(
        absl::StrCat("move distance must be in (0, ", options_.max_metres, "] metres, got ", request.metres));
  }
  using kinematics::DiscreteAction;
  int action = 0;
  switch (request.direction) {
    case MoveDirection::kForward: action = static_cast<int>(DiscreteAction::kForwardStraight); break;
    case MoveDirection::kBackward: action = static_cast<int>(DiscreteAction::kBackwardStraight); break;
    case MoveDirection::kLeft: action = static_cast<int>(DiscreteAction::kForwardLeftLarge); break;
    case MoveDirection::kRight: action = static_cast<int>(DiscreteAction::kForwardRightLarge); break;
  }
  const bool turning = request.direction == MoveDirection::kLeft || request.direction == MoveDirection::kRight;
  double travel_m = request.metres;
  if (travel_m == 0.0) {
    if (turning) {
      const double heading_rad = request.amount == MoveAmount::kLittle   ? options_.little_turn_rad
                                 : request.amount == MoveAmount::kNormal ? options_.normal_turn_rad
                                                                         : options_.lot_turn_rad;
      // Arc length = heading change x turning radius of the tightest arc.
      travel_m = heading_rad * model_.TurningRadius(kinematics::kSteeringLargeRad);
    } else {
      travel_m = request.amount == MoveAmount::kLittle   ? options_.little_m
                 : request.amount == MoveAmount::kNormal ? options_.normal_m
                                                         : options_.lot_m;
    }
  }
  const absl::StatusOr<kinematics::DriveCommand> command = kinematics::CommandForAction(action);
  if (!command.ok()) return command.status();
  const double metres_per_cycle = std::fabs(command->speed_mps) * options_.control_period_s;
  const int cycles = std::max(1, static_cast<int>(std::lround(travel_m / metres_per_cycle)));
  return std::vector<int>(cycles, action);
}

}  // namespace rackscan::navigation
