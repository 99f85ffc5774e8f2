#ifndef RACKSCAN_SERVICES_NAVIGATION_MOVE_PLANNER_H_
#define RACKSCAN_SERVICES_NAVIGATION_MOVE_PLANNER_H_

// Turns an operator's manual move ("forward", "a little bit to the left", "two metres back") into a sequence of
// the 15 discrete actions, one per control cycle.
//   forward / backward: straight at 0.3 m/s (actions 0 / 7) for the distance;
//   left / right: the tightest forward arc (actions 3 / 6), for an arc length that turns the vehicle by the
//   amount's heading change, or for the given metres of travel.
// Amounts: little = 0.3 m or 15 deg, normal = 1.0 m or 45 deg, lot = 3.0 m or 90 deg.

#include <vector>

#include "absl/status/statusor.h"
#include "common/kinematics/bicycle_model.h"

namespace rackscan::navigation {

enum class MoveDirection { kForward, kBackward, kLeft, kRight };
enum class MoveAmount { kLittle, kNormal, kLot };

struct MoveRequestSpec {
  MoveDirection direction = MoveDirection::kForward;
  // When metres > 0 it wins over the amount.
  MoveAmount amount = MoveAmount::kNormal;
  double metres = 0.0;
};

struct MovePlannerOptions {
  double control_period_s = 0.1;
  double little_m = 0.3;
  double normal_m = 1.0;
  double lot_m = 3.0;
  double little_turn_rad = 15.0 * M_PI / 180.0;
  double normal_turn_rad = 45.0 * M_PI / 180.0;
  double lot_turn_rad = 90.0 * M_PI / 180.0;
  double max_metres = 20.0;
};

class MovePlanner {
 public:
  MovePlanner(MovePlannerOptions options, kinematics::BicycleModel model);

  // The action indices, one per control cycle. INVALID_ARGUMENT for metres outside (0, max_metres] when given
  // (negative, NaN, too far).
  absl::StatusOr<std::vector<int>> Plan(const MoveRequestSpec& request) const;

 private:
  MovePlannerOptions options_;
  kinematics::BicycleModel model_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_MOVE_PLANNER_H_
