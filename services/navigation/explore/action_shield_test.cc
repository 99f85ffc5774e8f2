#include "services/navigation/explore/action_shield.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/kinematics/bicycle_model.h"
#include "services/navigation/ego_image.h"
#include "services/navigation/explore/training_env.h"

namespace rackscan::navigation {
namespace {

using kinematics::DiscreteAction;
using kinematics::kNumDiscreteActions;

bool IsForward(int action) { return action <= 6 || action == static_cast<int>(DiscreteAction::kForwardStraightFast); }

// Marks obstacle pixels along the vehicle-frame line x = x_m (a wall across the image).
void DrawWallAhead(EgoImage& ego, double x_m) {
  for (double y = -7.9; y <= 7.9; y += 0.05) {
    int row = 0;
    int column = 0;
    if (ego.VehicleToPixel(Eigen::Vector2d(x_m, y), &row, &column)) ego.Set(EgoImage::kObstacles, row, column);
  }
}

TEST(ActionShieldTest, NoObstacleAllowsEveryAction) {
  absl::StatusOr<ActionShield> shield = ActionShield::Create(ActionShieldOptions());
  ASSERT_TRUE(shield.ok()) << shield.status();
  const EgoImage ego(EgoImageOptions(), Pose2{3.0, -2.0, 0.7});
  const ShieldVerdict verdict = shield->Check(ego);
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    EXPECT_TRUE(verdict.allowed[action]) << kinematics::ActionName(action);
    EXPECT_TRUE(std::isinf(verdict.margins_m[action]));
  }
}

TEST(ActionShieldTest, AWallJustAheadForbidsDrivingForwardsButNotBackwards) {
  absl::StatusOr<ActionShield> shield = ActionShield::Create(ActionShieldOptions());
  ASSERT_TRUE(shield.ok()) << shield.status();
  EgoImage ego(EgoImageOptions(), Pose2{0.0, 0.0, 0.0});
  // The front disc (centre 1.2 m, radius 0.55 m) ends at 1.75 m; the wall pixels start at 1.75 m.
  DrawWallAhead(ego, 2.0);
  const ShieldVerdict verdict = shield->Check(ego);
  EXPECT_LT(verdict.current_margin_m, ActionShieldOptions().safety_margin_m);
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    EXPECT_EQ(verdict.allowed[action], !IsForward(action)) << kinematics::ActionName(action) << " margin "
                                                            << verdict.margins_m[action];
  }
}

TEST(ActionShieldTest, AWallFarAheadAllowsEveryAction) {
  absl::StatusOr<ActionShield> shield = ActionShield::Create(ActionShieldOptions());
  ASSERT_TRUE(shield.ok()) << shield.status();
  EgoImage ego(EgoImageOptions(), Pose2{0.0, 0.0, 0.0});
  DrawWallAhead(ego, 3.5);
  const ShieldVerdict verdict = shield->Check(ego);
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    EXPECT_TRUE(verdict.allowed[action]) << kinematics::ActionName(action);
    EXPECT_GT(verdict.margins_m[action], 0.5);
    EXPECT_LT(verdict.margins_m[action], 2.0);
  }
}

TEST(ActionShieldTest, WhenEveryActionGetsCloserThoseNearlyAsRoomyAsTheRoomiestAreAllowed) {
  const ActionShieldOptions options;
  absl::StatusOr<ActionShield> shield = ActionShield::Create(options);
  ASSERT_TRUE(shield.ok()) << shield.status();
  EgoImage ego(EgoImageOptions(), Pose2{0.0, 0.0, 0.0});
  // Walls as close ahead as behind: driving either way comes closer to one of them.
  DrawWallAhead(ego, 2.0);
  DrawWallAhead(ego, -0.8);
  const ShieldVerdict verdict = shield->Check(ego);
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    EXPECT_LT(verdict.margins_m[action], verdict.current_margin_m) << kinematics::ActionName(action);
  }
  int roomiest = 0;
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    if (verdict.margins_m[action] > verdict.margins_m[roomiest]) roomiest = action;
  }
  int allowed = 0;
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    const bool nearly_as_roomy =
        verdict.margins_m[action] >= verdict.margins_m[roomiest] - options.roomiest_tolerance_m;
    EXPECT_EQ(verdict.allowed[action], nearly_as_roomy) << kinematics::ActionName(action);
    allowed += verdict.allowed[action] ? 1 : 0;
  }
  EXPECT_TRUE(verdict.allowed[roomiest]);
  EXPECT_GT(allowed, 1) << "here several actions lie within the tolerance of the roomiest";
  EXPECT_LT(allowed, kNumDiscreteActions);
  // With no tolerance, the roomiest alone.
  ActionShieldOptions strict = options;
  strict.roomiest_tolerance_m = 0.0;
  const ShieldVerdict strict_verdict = ActionShield::Create(strict)->Check(ego);
  int strict_allowed = 0;
  for (int action = 0; action < kNumDiscreteActions; ++action) strict_allowed += strict_verdict.allowed[action] ? 1 : 0;
  EXPECT_EQ(strict_allowed, 1);
}

// The shield's promise in the 2D environment: an action it allows (margin >= safety_margin_m on its image) does
// not collide by the environment's own test. That holds when the image never overstates the room by more than
// the safety margin. Checked at the poses of seeded random walks through generated warehouses.
TEST(ActionShieldTest, OnTheObstacleBoundsImageTheRoomIsNeverOverstatedByMoreThanTheMargin) {
  const ActionShieldOptions options;
  absl::StatusOr<ActionShield> shield = ActionShield::Create(options);
  ASSERT_TRUE(shield.ok()) << shield.status();
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(TrainingEnvOptions());
  ASSERT_TRUE(env.ok()) << env.status();
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> random_action(0, kNumDiscreteActions - 1);
  double worst_bounds_overstatement_m = -1e9;
  double worst_point_sampled_overstatement_m = -1e9;
  int poses = 0;
  for (uint64_t warehouse = 2000; poses < 4000; ++warehouse) {
    ASSERT_TRUE(env->Reset(warehouse).ok());
    for (int step = 0; step < 300 && env->running(); ++step) {
      const double truth_m = env->FootprintMargin(env->pose());
      const EgoImage bounds = env->ObserveObstacleBounds();
      const EgoImage point_sampled = env->Observe();
      // Near every obstacle pixel of the policy's image the bounds image has one: the occupied cell under its
      // centre holds a sample point of the finer image, at most a cell's diagonal away (3 fine pixels).
      constexpr int kUp = kObstacleBoundsUpsampling;
      constexpr int kReachPx = 3;
      const int fine_size = bounds.options().size_px;
      for (int row = 0; row < point_sampled.options().size_px; ++row) {
        for (int column = 0; column < point_sampled.options().size_px; ++column) {
          if (point_sampled.at(EgoImage::kObstacles, row, column) < 0.5F) continue;
          float marked = 0.0F;
          for (int r = std::max(0, kUp * row - kReachPx); r < std::min(fine_size, kUp * (row + 1) + kReachPx); ++r) {
            for (int c = std::max(0, kUp * column - kReachPx); c < std::min(fine_size, kUp * (column + 1) + kReachPx);
                 ++c) {
              marked += bounds.at(EgoImage::kObstacles, r, c);
            }
          }
          ASSERT_GT(marked, 0.0F) << "warehouse " << warehouse << " pixel " << row << ", " << column;
        }
      }
      const double on_bounds_m = shield->Check(bounds).current_margin_m;
      const double on_point_sampled_m = shield->Check(point_sampled).current_margin_m;
      if (std::isfinite(on_bounds_m)) {
        worst_bounds_overstatement_m = std::max(worst_bounds_overstatement_m, on_bounds_m - truth_m);
      }
      if (std::isfinite(on_point_sampled_m)) {
        worst_point_sampled_overstatement_m =
            std::max(worst_point_sampled_overstatement_m, on_point_sampled_m - truth_m);
      }
      ++poses;
      ASSERT_TRUE(env->Step(random_action(rng)).ok());
    }
  }
  EXPECT_LT(worst_bounds_overstatement_m, options.safety_margin_m) << poses << " poses";
  // The point-sampled image can miss a cell altogether, which is why the shield does not check against it.
  EXPECT_GT(worst_point_sampled_overstatement_m, options.safety_margin_m) << poses << " poses";
}

TEST(ActionShieldTest, BadOptionsAreInvalidArgument) {
  ActionShieldOptions options;
  options.substeps = 0;
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
  options = ActionShieldOptions();
  options.footprint.radius_m = 0.0;
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
  options = ActionShieldOptions();
  options.safety_margin_m = -0.1;
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
  options = ActionShieldOptions();
  options.roomiest_tolerance_m = std::nan("");
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
  options = ActionShieldOptions();
  options.kinematics.wheelbase_m = 0.0;
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
}

}  // namespace
}  // namespace rackscan::navigation
