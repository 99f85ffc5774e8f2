#include "common/kinematics/bicycle_model.h"

#include <cmath>
#include <limits>
#include <set>

#include "gtest/gtest.h"

namespace rackscan::kinematics {
namespace {

BicycleModel PaperModel() {
  auto model = BicycleModel::Create(BicycleModelParams{});
  EXPECT_TRUE(model.ok()) << model.status();
  return *model;
}

// Integrates in many tiny explicit steps; an independent reference for the closed-form arc.
Pose2 IntegrateEulerReference(const BicycleModel& model, Pose2 pose, const DriveCommand& command,
                              double duration_s, int steps) {
  const double dt_s = duration_s / steps;
  for (int i = 0; i < steps; ++i) {
    pose.x_m += command.speed_mps * std::cos(pose.yaw_rad) * dt_s;
    pose.y_m += command.speed_mps * std::sin(pose.yaw_rad) * dt_s;
    pose.yaw_rad += model.YawRate(command) * dt_s;
  }
  pose.yaw_rad = WrapAngleRad(pose.yaw_rad);
  return pose;
}

TEST(BicycleModelTest, ConstantSteeringDrivesTheCircleOfThePaperRadius) {
  const BicycleModel model = PaperModel();
  for (double steering_rad : {kSteeringSmallRad, kSteeringMediumRad, kSteeringLargeRad, -kSteeringMediumRad}) {
    const double tan_d = std::tan(steering_rad);
    const double expected_radius_m = std::abs((1.5 - 0.15 * tan_d) / tan_d);
    EXPECT_NEAR(model.TurningRadius(steering_rad), expected_radius_m, 1e-12);
    const Pose2 start{2.0, -1.0, 0.3};
    // The circle centre lies on the left (or right) normal of the start heading.
    const double side = steering_rad > 0 ? 1.0 : -1.0;
    const Eigen::Vector2d centre(start.x_m - side * expected_radius_m * std::sin(start.yaw_rad),
                                 start.y_m + side * expected_radius_m * std::cos(start.yaw_rad));
    const DriveCommand command{kSlowSpeedMps, steering_rad};
    double max_deviation_m = 0.0;
    Pose2 pose = start;
    for (int step = 0; step < 400; ++step) {
      pose = model.IntegrateUnchecked(pose, command, 0.1);
      const double radius_m = (Eigen::Vector2d(pose.x_m, pose.y_m) - centre).norm();
      max_deviation_m = std::max(max_deviation_m, std::abs(radius_m - expected_radius_m));
    }
    EXPECT_LT(max_deviation_m, 1e-9) << "steering " << steering_rad;
  }
}

TEST(BicycleModelTest, FullCircleReturnsToTheStart) {
  const BicycleModel model = PaperModel();
  const DriveCommand command{kSlowSpeedMps, kSteeringLargeRad};
  const double period_s = 2.0 * M_PI / std::abs(model.YawRate(command));
  const Pose2 start{1.0, 1.0, -0.7};
  auto end = model.Integrate(start, command, period_s);
  ASSERT_TRUE(end.ok()) << end.status();
  EXPECT_NEAR(end->x_m, start.x_m, 1e-9);
  EXPECT_NEAR(end->y_m, start.y_m, 1e-9);
  EXPECT_NEAR(WrapAngleRad(end->yaw_rad - start.yaw_rad), 0.0, 1e-9);
}

TEST(BicycleModelTest, ClosedFormAgreesWithFineEulerIntegration) {
  const BicycleModel model = PaperModel();
  const Pose2 start{0.0, 0.0, 1.0};
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    const DriveCommand command = *CommandForAction(action);
    const Pose2 exact = model.IntegrateUnchecked(start, command, 5.0);
    const Pose2 reference = IntegrateEulerReference(model, start, command, 5.0, 200000);
    EXPECT_NEAR(exact.x_m, reference.x_m, 1e-4) << ActionName(action);
    EXPECT_NEAR(exact.y_m, reference.y_m, 1e-4) << ActionName(action);
    EXPECT_NEAR(WrapAngleRad(exact.yaw_rad - reference.yaw_rad), 0.0, 1e-4) << ActionName(action);
  }
}

TEST(BicycleModelTest, StraightCommandMovesAlongTheHeading) {
  const BicycleModel model = PaperModel();
  const Pose2 end = model.IntegrateUnchecked(Pose2{1.0, 2.0, M_PI_2}, DriveCommand{0.5, 0.0}, 4.0);
  EXPECT_NEAR(end.x_m, 1.0, 1e-12);
  EXPECT_NEAR(end.y_m, 4.0, 1e-12);
  EXPECT_NEAR(end.yaw_rad, M_PI_2, 1e-12);
}

TEST(BicycleModelTest, SplittingAnIntervalGivesTheSamePose) {
  const BicycleModel model = PaperModel();
  const DriveCommand command{-kSlowSpeedMps, -kSteeringMediumRad};
  const Pose2 start{3.0, -2.0, 2.5};
  const Pose2 once = model.IntegrateUnchecked(start, command, 3.0);
  Pose2 stepped = start;
  for (int i = 0; i < 30; ++i) stepped = model.IntegrateUnchecked(stepped, command, 0.1);
  EXPECT_NEAR(once.x_m, stepped.x_m, 1e-10);
  EXPECT_NEAR(once.y_m, stepped.y_m, 1e-10);
  EXPECT_NEAR(WrapAngleRad(once.yaw_rad - stepped.yaw_rad), 0.0, 1e-10);
}

TEST(BicycleModelTest, SteeringForCurvatureInvertsCurvature) {
  const BicycleModel model = PaperModel();
  for (double steering_rad : {-0.6, -0.2, 0.0, 0.1, 0.45}) {
    EXPECT_NEAR(model.SteeringForCurvature(model.Curvature(steering_rad)), steering_rad, 1e-12);
  }
}

TEST(BicycleModelTest, HasFifteenDistinctActionsWithThePaperSpeeds) {
  std::set<std::pair<double, double>> commands;
  int forward_slow = 0;
  int backward_slow = 0;
  int fast = 0;
  for (int action = 0; action < kNumDiscreteActions; ++action) {
    auto command = CommandForAction(action);
    ASSERT_TRUE(command.ok());
    commands.insert({command->speed_mps, command->steering_rad});
    if (command->speed_mps == kSlowSpeedMps) ++forward_slow;
    if (command->speed_mps == -kSlowSpeedMps) ++backward_slow;
    if (command->speed_mps == kFastSpeedMps) {
      ++fast;
      EXPECT_EQ(command->steering_rad, 0.0);
    }
  }
  EXPECT_EQ(commands.size(), 15u);
  EXPECT_EQ(forward_slow, 7);
  EXPECT_EQ(backward_slow, 7);
  EXPECT_EQ(fast, 1);
  EXPECT_EQ(ActionName(static_cast<int>(DiscreteAction::kForwardLeftLarge)), "forward_left_large");
  EXPECT_EQ(CommandForAction(static_cast<int>(DiscreteAction::kForwardLeftLarge))->steering_rad, kSteeringLargeRad);
}

TEST(BicycleModelTest, RejectsBadActionsCommandsAndParams) {
  EXPECT_EQ(CommandForAction(15).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CommandForAction(-1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ActionName(99), "invalid");
  const BicycleModel model = PaperModel();
  EXPECT_FALSE(model.Integrate(Pose2{}, DriveCommand{std::nan(""), 0.0}, 1.0).ok());
  EXPECT_FALSE(model.Integrate(Pose2{}, DriveCommand{0.3, 0.9}, 1.0).ok());
  EXPECT_FALSE(model.Integrate(Pose2{}, DriveCommand{0.3, 0.0}, -1.0).ok());
  EXPECT_FALSE(model.Integrate(Pose2{std::numeric_limits<double>::infinity(), 0, 0}, DriveCommand{}, 1.0).ok());
  BicycleModelParams bad;
  bad.wheelbase_m = 0.0;
  EXPECT_FALSE(BicycleModel::Create(bad).ok());
  bad = BicycleModelParams{};
  bad.max_steering_rad = 1.5;  // beyond atan(l / a) = 1.471 rad the denominator changes sign
  EXPECT_FALSE(BicycleModel::Create(bad).ok());
}

}  // namespace
}  // namespace rackscan::kinematics
