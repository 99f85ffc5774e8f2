#include "services/navigation/explore/action_shield.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/kinematics/bicycle_model.h"
#include "services/navigation/ego_image.h"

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

TEST(ActionShieldTest, WhenEveryActionGetsCloserOnlyTheRoomiestIsAllowed) {
  absl::StatusOr<ActionShield> shield = ActionShield::Create(ActionShieldOptions());
  ASSERT_TRUE(shield.ok()) << shield.status();
  EgoImage ego(EgoImageOptions(), Pose2{0.0, 0.0, 0.0});
  // Walls as close ahead as behind: driving either way comes closer to one of them.
  DrawWallAhead(ego, 2.0);
  DrawWallAhead(ego, -0.8);
  const ShieldVerdict verdict = shield->Check(ego);
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    EXPECT_LT(verdict.margins_m[action], verdict.current_margin_m) << kinematics::ActionName(action);
  }
  int allowed = 0;
  int roomiest = 0;
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    allowed += verdict.allowed[action] ? 1 : 0;
    if (verdict.margins_m[action] > verdict.margins_m[roomiest]) roomiest = action;
  }
  EXPECT_EQ(allowed, 1);
  EXPECT_TRUE(verdict.allowed[roomiest]);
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
  options.kinematics.wheelbase_m = 0.0;
  EXPECT_TRUE(absl::IsInvalidArgument(ActionShield::Create(options).status()));
}

}  // namespace
}  // namespace rackscan::navigation
