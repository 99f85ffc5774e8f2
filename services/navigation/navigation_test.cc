#include <cmath>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "services/navigation/ego_image.h"
#include "services/navigation/move_planner.h"
#include "services/navigation/safety_monitor.h"
#include "services/navigation/vehicle_controller.h"

namespace rackscan::navigation {
namespace {

using kinematics::DiscreteAction;
using ::testing::Each;
using ::testing::Eq;
using ::testing::HasSubstr;

kinematics::BicycleModel Model() { return *kinematics::BicycleModel::Create(kinematics::BicycleModelParams()); }

TEST(MovePlannerTest, ALittleBitToTheLeftIsAShortTightLeftArc) {
  const MovePlanner planner(MovePlannerOptions(), Model());
  MoveRequestSpec request;
  request.direction = MoveDirection::kLeft;
  request.amount = MoveAmount::kLittle;
  const auto actions = planner.Plan(request);
  ASSERT_TRUE(actions.ok());
  EXPECT_THAT(*actions, Each(Eq(static_cast<int>(DiscreteAction::kForwardLeftLarge))));
  // 15 degrees on the tightest arc at 0.3 m/s and 10 Hz: the heading change must come out at 15 degrees.
  const double radius = Model().TurningRadius(kinematics::kSteeringLargeRad);
  const double travelled = actions->size() * 0.3 * 0.1;
  EXPECT_NEAR(travelled / radius, 15.0 * M_PI / 180.0, 0.03 / radius + 1e-9);
  request.amount = MoveAmount::kLot;
  EXPECT_GT(planner.Plan(request)->size(), actions->size());
}

TEST(MovePlannerTest, MetresWinOverAmountAndBadDistancesAreRejected) {
  const MovePlanner planner(MovePlannerOptions(), Model());
  MoveRequestSpec request;
  request.direction = MoveDirection::kBackward;
  request.metres = 1.5;
  const auto actions = planner.Plan(request);
  ASSERT_TRUE(actions.ok());
  EXPECT_EQ(actions->size(), 50u);  // 1.5 m at 0.3 m/s in 0.1 s cycles
  EXPECT_THAT(*actions, Each(Eq(static_cast<int>(DiscreteAction::kBackwardStraight))));
  request.metres = -1;
  EXPECT_EQ(planner.Plan(request).status().code(), absl::StatusCode::kInvalidArgument);
  request.metres = 500;
  EXPECT_EQ(planner.Plan(request).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SafetyMonitorTest, EnvelopeGrowsWithSpeed) {
  const SafetyMonitor safety{SafetyOptions(), Model()};
  EXPECT_LT(safety.EnvelopeM(0.3), safety.EnvelopeM(0.5));
  EXPECT_NEAR(safety.EnvelopeM(0.0), SafetyOptions().stop_margin_m, 1e-12);
}

TEST(SafetyMonitorTest, StopsForAnObstacleAheadButNotBesideOrBehind) {
  const SafetyMonitor safety{SafetyOptions(), Model()};
  const int forward = static_cast<int>(DiscreteAction::kForwardStraight);
  // 0.3 m ahead of the bumper (front at 1.4 m).
  EXPECT_EQ(safety.Check(forward, Pose2(), {Eigen::Vector3f(1.7f, 0.0f, 1.0f)}, {}).verdict, SafetyVerdict::kStop);
  EXPECT_EQ(safety.Check(forward, Pose2(), {Eigen::Vector3f(1.7f, 1.5f, 1.0f)}, {}).verdict, SafetyVerdict::kClear);
  EXPECT_EQ(safety.Check(forward, Pose2(), {Eigen::Vector3f(-2.0f, 0.0f, 1.0f)}, {}).verdict, SafetyVerdict::kClear);
  // Floor returns are not obstacles.
  EXPECT_EQ(safety.Check(forward, Pose2(), {Eigen::Vector3f(1.7f, 0.0f, 0.02f)}, {}).verdict, SafetyVerdict::kClear);
  // A wall taller than the obstacle band: its cells' tops sit at the band's upper edge (2.3 m).
  EXPECT_EQ(safety.Check(forward, Pose2(), {Eigen::Vector3f(1.7f, 0.0f, 2.28f)}, {}).verdict, SafetyVerdict::kStop);
  // Reversing checks behind.
  const int backward = static_cast<int>(DiscreteAction::kBackwardStraight);
  EXPECT_EQ(safety.Check(backward, Pose2(), {Eigen::Vector3f(-0.9f, 0.0f, 1.0f)}, {}).verdict, SafetyVerdict::kStop);
}

// A tight right turn swings the body's front into what stands to the front right; a straight corridor would
// see nothing there. The same point does not stop a left turn or straight driving.
TEST(SafetyMonitorTest, ATurnIsCheckedAlongThePathItSweeps) {
  const SafetyMonitor safety{SafetyOptions(), Model()};
  const std::vector<Eigen::Vector3f> front_right = {Eigen::Vector3f(1.6f, -0.95f, 1.0f)};
  const int right = static_cast<int>(DiscreteAction::kForwardRightLarge);
  const int left = static_cast<int>(DiscreteAction::kForwardLeftLarge);
  const int straight = static_cast<int>(DiscreteAction::kForwardStraight);
  const SafetyDecision turning = safety.Check(right, Pose2(), front_right, {});
  EXPECT_EQ(turning.verdict, SafetyVerdict::kStop) << turning.reason;
  EXPECT_EQ(safety.Check(left, Pose2(), front_right, {}).verdict, SafetyVerdict::kClear);
  EXPECT_EQ(safety.Check(straight, Pose2(), front_right, {}).verdict, SafetyVerdict::kClear);
}

TEST(SafetyMonitorTest, FastActionIsSlowedBeforeItIsStopped) {
  const SafetyMonitor safety{SafetyOptions(), Model()};
  const int fast = static_cast<int>(DiscreteAction::kForwardStraightFast);
  const double envelope = safety.EnvelopeM(0.5);
  const float x = static_cast<float>(1.4 + 1.5 * envelope);
  const SafetyDecision decision = safety.Check(fast, Pose2(), {Eigen::Vector3f(x, 0.0f, 1.0f)}, {});
  EXPECT_EQ(decision.verdict, SafetyVerdict::kSlow);
  EXPECT_EQ(decision.action, static_cast<int>(DiscreteAction::kForwardStraight));
}

// A report the check cannot place is refused rather than passed by as if the vehicle were not there, and a
// report without a size keeps the default body: a forklift 1.0 m ahead of the bumper's line, reported as a
// point, would have let the AGV drive into its side.
TEST(SafetyMonitorTest, AVehicleReportWithoutAPlaceIsRefusedAndWithoutASizeKeepsTheDefaultBody) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(MakeDynamicVehicleEstimate(Eigen::Vector2d(nan, 0.0), Eigen::Vector2d::Zero(), 2.0, 1.0).ok());
  EXPECT_FALSE(MakeDynamicVehicleEstimate(Eigen::Vector2d(3.0, 0.0), Eigen::Vector2d(INFINITY, 0.0), 2.0, 1.0).ok());
  absl::StatusOr<DynamicVehicleEstimate> unsized =
      MakeDynamicVehicleEstimate(Eigen::Vector2d(2.4, 0.0), Eigen::Vector2d::Zero(), 0.0, nan);
  ASSERT_TRUE(unsized.ok()) << unsized.status();
  EXPECT_EQ(unsized->length_m, DynamicVehicleEstimate().length_m);
  EXPECT_EQ(unsized->width_m, DynamicVehicleEstimate().width_m);
  const SafetyMonitor safety{SafetyOptions(), Model()};
  const int forward = static_cast<int>(DiscreteAction::kForwardStraight);
  EXPECT_EQ(safety.Check(forward, Pose2(), {}, {*unsized}).verdict, SafetyVerdict::kStop);
}

TEST(SafetyMonitorTest, AVehicleCrossingThePathStopsTheAgv) {
  const SafetyMonitor safety{SafetyOptions(), Model()};
  const int forward = static_cast<int>(DiscreteAction::kForwardStraight);
  // A forklift 3 m ahead, 4 m to the right, driving left at 2 m/s: in the corridor within the horizon.
  DynamicVehicleEstimate crossing;
  crossing.position_world = Eigen::Vector2d(3.0, -4.0);
  crossing.velocity_world = Eigen::Vector2d(0.0, 2.0);
  const SafetyDecision decision = safety.Check(forward, Pose2(), {}, {crossing});
  EXPECT_EQ(decision.verdict, SafetyVerdict::kStop);
  EXPECT_THAT(decision.reason, HasSubstr("moving vehicle"));
  // The same vehicle driving away is no reason to stop.
  crossing.velocity_world = Eigen::Vector2d(0.0, -2.0);
  EXPECT_EQ(safety.Check(forward, Pose2(), {}, {crossing}).verdict, SafetyVerdict::kClear);
}

TEST(EgoImageTest, VehicleFrameIsHeadingUpAndLeftIsLeft) {
  // Heading +y in the world, 0.25 m pixels, vehicle at the centre pixel corner (32, 32).
  EgoImage ego(EgoImageOptions(), Pose2{10.0, 5.0, M_PI / 2});
  // 16 rows up is 3.875 m ahead (pixel centre), i.e. world +y.
  const Eigen::Vector2d ahead = ego.PixelToWorld(16, 32);
  EXPECT_NEAR(ahead.x(), 10.125, 1e-9);
  EXPECT_NEAR(ahead.y(), 8.875, 1e-9);
  // 8 columns left is 1.875 m to the vehicle's left, i.e. world -x.
  const Eigen::Vector2d left = ego.PixelToWorld(32, 24);
  EXPECT_NEAR(left.x(), 8.125, 1e-9);
  EXPECT_NEAR(left.y(), 4.875, 1e-9);
  int row = 0;
  int column = 0;
  ASSERT_TRUE(ego.WorldToPixel(ahead, &row, &column));
  EXPECT_EQ(row, 16);
  EXPECT_EQ(column, 32);
  ASSERT_TRUE(ego.WorldToPixel(left, &row, &column));
  EXPECT_EQ(row, 32);
  EXPECT_EQ(column, 24);
  EXPECT_FALSE(ego.WorldToPixel(Eigen::Vector2d(100.0, 5.0), &row, &column));
  ego.DrawWorldRectangle(EgoImage::kExploreAreas, ahead, 1.0, 1.0, 0.0);
  EXPECT_EQ(ego.at(EgoImage::kExploreAreas, 16, 32), 1.0f);
  EXPECT_EQ(ego.at(EgoImage::kObstacles, 16, 32), 0.0f);
}

class VehicleControllerTest : public ::testing::Test {
 protected:
  VehicleControllerTest() : planner_(MovePlannerOptions(), Model()), safety_(SafetyOptions(), Model()) {
    ExplorationPolicyOptions options;
    options.backend = "random";
    options.seed = 3;
    controller_ = std::make_unique<VehicleController>("agv-1", VehicleControllerOptions(), &planner_, &safety_,
                                                      *CreateExplorationPolicy(options));
  }
  MovePlanner planner_;
  SafetyMonitor safety_;
  std::unique_ptr<VehicleController> controller_;
};

TEST_F(VehicleControllerTest, ManualMoveRunsItsActionsThenHolds) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  MoveRequestSpec request;
  request.direction = MoveDirection::kForward;
  request.metres = 0.3;  // 10 cycles
  ASSERT_TRUE(controller_->Move(request).ok());
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(controller_->Tick(0.1 * i).action, static_cast<int>(DiscreteAction::kForwardStraight));
  }
  EXPECT_EQ(controller_->Tick(1.0).action, -1);
  EXPECT_EQ(controller_->mode(), Mode::kManual);
}

TEST_F(VehicleControllerTest, StopPreemptsExploreWithinOneCycle) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  controller_->SetMode(Mode::kExplore);
  const ControlOutput exploring = controller_->Tick(0.1);
  EXPECT_EQ(exploring.mode, Mode::kExplore);
  EXPECT_GE(exploring.action, 0);
  controller_->Stop("speech");
  const ControlOutput stopped = controller_->Tick(0.2);
  EXPECT_EQ(stopped.action, -1);
  EXPECT_EQ(stopped.speed_mps, 0.0);
  EXPECT_EQ(stopped.mode, Mode::kStopped);
  EXPECT_EQ(controller_->stop_source(), "speech");
  // It stays stopped until told otherwise.
  EXPECT_EQ(controller_->Tick(0.3).action, -1);
}

TEST_F(VehicleControllerTest, AStopWinsOverAMoveThatArrivesBeforeTheNextCycle) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  MoveRequestSpec request;
  request.metres = 0.3;
  ASSERT_TRUE(controller_->Move(request).ok());
  EXPECT_GE(controller_->Tick(0.1).action, 0);
  controller_->Stop("operator");
  ASSERT_TRUE(controller_->Move(request).ok());  // lands in the same control cycle as the stop
  const ControlOutput stopped = controller_->Tick(0.2);
  EXPECT_EQ(stopped.action, -1);
  EXPECT_EQ(stopped.speed_mps, 0.0);
  EXPECT_EQ(stopped.safety_reason, "stopped by operator");
  // The move that came after the stop runs from the cycle after.
  EXPECT_EQ(controller_->mode(), Mode::kManual);
  EXPECT_GE(controller_->Tick(0.3).action, 0);
}

TEST(EgoImageTest, ATrajectoryThatJumpsFarAwayIsDrawnOnlyWhereItCrossesTheImage) {
  EgoImage ego(EgoImageOptions(), Pose2{0.0, 0.0, 0.0});
  // A wild pose 1e8 m away between two points at the vehicle: the segments pass through the image.
  ego.DrawWorldPolyline(EgoImage::kTrajectory, {Eigen::Vector2d(-1.0, 0.0), Eigen::Vector2d(1e8, 0.0),
                                                Eigen::Vector2d(1.0, 0.0), Eigen::Vector2d(std::nan(""), 0.0)});
  int row = 0;
  int column = 0;
  ASSERT_TRUE(ego.WorldToPixel(Eigen::Vector2d(5.0, 0.0), &row, &column));
  EXPECT_EQ(ego.at(EgoImage::kTrajectory, row, column), 1.0f);
  ASSERT_TRUE(ego.WorldToPixel(Eigen::Vector2d(0.0, 3.0), &row, &column));
  EXPECT_EQ(ego.at(EgoImage::kTrajectory, row, column), 0.0f);
}

TEST_F(VehicleControllerTest, AMoveHeldUpByACrossingVehicleGoesItsWholeDistanceAfterwards) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  MoveRequestSpec request;
  request.metres = 0.3;  // 10 cycles of forward straight
  ASSERT_TRUE(controller_->Move(request).ok());
  int sent = 0;
  double now_s = 0.0;
  for (int i = 0; i < 3; ++i) sent += controller_->Tick(now_s += 0.1).action >= 0 ? 1 : 0;
  DynamicVehicleEstimate crossing;
  crossing.position_world = Eigen::Vector2d(3.0, -3.0);
  crossing.velocity_world = Eigen::Vector2d(0.0, 2.0);
  controller_->UpdateDynamicVehicles({crossing}, now_s);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(controller_->Tick(now_s += 0.1).action, -1);
  controller_->UpdateDynamicVehicles({}, now_s);  // it has passed (and was moving: not held as stopped)
  controller_->UpdateSensing(Pose2(), {}, 0.0, now_s);
  for (int i = 0; i < 20; ++i) sent += controller_->Tick(now_s += 0.1).action >= 0 ? 1 : 0;
  EXPECT_EQ(sent, 10);
}

// A move held up in front of an obstacle does not block the next one: the latest move replaces it, so the
// vehicle can be backed out. A move held up for longer than max_move_hold_s is given up.
TEST_F(VehicleControllerTest, ANewMoveReplacesAHeldUpOneAndAHeldUpMoveIsGivenUp) {
  // 0.3 m ahead of the bumper (front at 1.4 m), as in SafetyMonitorTest.StopsForAnObstacleAhead...
  const std::vector<Eigen::Vector3f> wall_ahead = {Eigen::Vector3f(1.7F, 0.0F, 1.0F), Eigen::Vector3f(1.7F, 0.3F, 1.0F),
                                                   Eigen::Vector3f(1.7F, -0.3F, 1.0F)};
  double now_s = 0.0;
  controller_->UpdateSensing(Pose2(), wall_ahead, 0.0, now_s);
  MoveRequestSpec forward;
  forward.metres = 1.0;
  ASSERT_TRUE(controller_->Move(forward).ok());
  EXPECT_EQ(controller_->Tick(now_s += 0.1).action, -1);  // the wall stops it
  MoveRequestSpec back;
  back.direction = MoveDirection::kBackward;
  back.metres = 0.3;
  ASSERT_TRUE(controller_->Move(back).ok());
  controller_->UpdateSensing(Pose2(), wall_ahead, 0.0, now_s);
  const ControlOutput backing = controller_->Tick(now_s += 0.1);
  EXPECT_EQ(backing.action, static_cast<int>(DiscreteAction::kBackwardStraight));

  ASSERT_TRUE(controller_->Move(forward).ok());
  ControlOutput last;
  for (int i = 0; i < 120; ++i) {  // 12 s in front of the wall
    controller_->UpdateSensing(Pose2(), wall_ahead, 0.0, now_s);
    last = controller_->Tick(now_s += 0.1);
    EXPECT_EQ(last.action, -1);
  }
  // Given up: with the wall gone, nothing moves.
  controller_->UpdateSensing(Pose2(), {}, 0.0, now_s);
  EXPECT_EQ(controller_->Tick(now_s += 0.1).action, -1);
}

// A list of vehicles that no fresh report follows (the detection stream failed or hangs) is dropped after
// vehicle_report_timeout_s; only the stopped-vehicle memory's slow vehicles would stay.
TEST_F(VehicleControllerTest, AVehicleListWithoutFreshReportsIsDropped) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  DynamicVehicleEstimate crossing;
  crossing.position_world = Eigen::Vector2d(3.0, -3.0);
  crossing.velocity_world = Eigen::Vector2d(0.0, 2.0);
  controller_->UpdateDynamicVehicles({crossing}, 0.0);
  controller_->Tick(0.5);
  EXPECT_EQ(controller_->dynamic_vehicle_count(), 1u);
  controller_->Tick(1.2);  // 1.2 s without a report
  EXPECT_EQ(controller_->dynamic_vehicle_count(), 0u);
}

TEST_F(VehicleControllerTest, NoFreshSensingMeansNoMotion) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  MoveRequestSpec request;
  ASSERT_TRUE(controller_->Move(request).ok());
  const ControlOutput output = controller_->Tick(5.0);  // sensing is 5 s old
  EXPECT_EQ(output.action, -1);
  EXPECT_THAT(output.safety_reason, HasSubstr("no fresh lidar"));
}

TEST_F(VehicleControllerTest, ACrossingVehicleStopsAManualMove) {
  controller_->UpdateSensing(Pose2(), {}, 0.0, 0.0);
  MoveRequestSpec request;
  request.metres = 3.0;
  ASSERT_TRUE(controller_->Move(request).ok());
  EXPECT_GE(controller_->Tick(0.1).action, 0);
  DynamicVehicleEstimate crossing;
  crossing.position_world = Eigen::Vector2d(3.0, -3.0);
  crossing.velocity_world = Eigen::Vector2d(0.0, 2.0);
  controller_->UpdateDynamicVehicles({crossing}, 0.2);
  const ControlOutput output = controller_->Tick(0.2);
  EXPECT_EQ(output.action, -1);
  EXPECT_THAT(output.safety_reason, HasSubstr("moving vehicle"));
}

// A forklift about to cross the path ahead is in the safety check but not in the ego image, so the policies' own
// checks see open floor. The rl and frontier backends must still choose among the actions the safety monitor
// lets through (backing off, or turning away), not propose moves it would stop.
TEST(VehicleControllerExploreTest, PoliciesChooseAmongTheActionsTheSafetyMonitorAllows) {
  MovePlanner planner(MovePlannerOptions(), Model());
  SafetyMonitor safety(SafetyOptions(), Model());
  DynamicVehicleEstimate crossing;
  crossing.position_world = Eigen::Vector2d(3.0, -3.0);
  crossing.velocity_world = Eigen::Vector2d(0.0, 2.0);
  ASSERT_EQ(safety.Check(static_cast<int>(DiscreteAction::kForwardStraight), Pose2(), {}, {crossing}).action, -1);
  for (const std::string backend : {"rl", "frontier"}) {
    ExplorationPolicyOptions options;
    options.backend = backend;
    options.seed = 5;
    VehicleController controller("agv-1", VehicleControllerOptions(), &planner, &safety,
                                 *CreateExplorationPolicy(options));
    controller.SetMode(Mode::kExplore);
    controller.UpdateDynamicVehicles({crossing}, 0.0);
    for (int i = 0; i < 30; ++i) {
      controller.UpdateSensing(Pose2(), {}, 0.0, 0.1 * i);
      const ControlOutput output = controller.Tick(0.1 * i);
      ASSERT_GE(output.action, 0) << backend << " proposed an action the monitor stopped: " << output.safety_reason;
    }
  }
}

// The policies were trained (rl) and tuned (frontier) choosing every 0.5 s; the controller ticks at 10 Hz and
// holds each choice for the policy's decision period. A seeded random policy changes its action at nearly every
// call, so without the hold 30 ticks would show about 28 changes.
TEST(VehicleControllerExploreTest, HoldsThePolicysChoiceForItsDecisionPeriod) {
  MovePlanner planner(MovePlannerOptions(), Model());
  SafetyMonitor safety(SafetyOptions(), Model());
  ExplorationPolicyOptions options;
  options.backend = "random";
  options.seed = 3;
  VehicleControllerOptions controller_options;
  ASSERT_DOUBLE_EQ(controller_options.policy_decision_period_s, 0.5);
  VehicleController controller("agv-1", controller_options, &planner, &safety, *CreateExplorationPolicy(options));
  controller.SetMode(Mode::kExplore);
  int changes = 0;
  int previous = -2;
  constexpr int kTicks = 30;  // 3 s at 10 Hz: six decision periods
  for (int i = 0; i < kTicks; ++i) {
    controller.UpdateSensing(Pose2(), {}, 0.0, 0.1 * i);
    const int action = controller.Tick(0.1 * i).action;
    if (previous != -2 && action != previous) ++changes;
    previous = action;
  }
  EXPECT_LE(changes, 6);
  EXPECT_GE(changes, 2);  // it does choose again
}

TEST_F(VehicleControllerTest, EgoImageCarriesObstaclesExploreAreasAndTrajectory) {
  controller_->UpdateSensing(Pose2{0, 0, 0}, {Eigen::Vector3f(2.0f, 0.0f, 1.0f)}, 0.0, 0.0);
  controller_->UpdateSensing(Pose2{1, 0, 0}, {Eigen::Vector3f(2.0f, 0.0f, 1.0f)}, 0.0, 0.1);
  Cuboid area;
  area.center_m = Eigen::Vector3d(1.0, 3.0, 1.0);
  area.size_m = Eigen::Vector3d(1.0, 1.0, 1.0);
  controller_->UpdateExploreAreas({area});
  const EgoImage ego = controller_->BuildEgoImage();
  int row = 0;
  int column = 0;
  ASSERT_TRUE(ego.VehicleToPixel(Eigen::Vector2d(2.0, 0.0), &row, &column));
  EXPECT_EQ(ego.at(EgoImage::kObstacles, row, column), 1.0f);
  ASSERT_TRUE(ego.WorldToPixel(Eigen::Vector2d(1.0, 3.0), &row, &column));
  EXPECT_EQ(ego.at(EgoImage::kExploreAreas, row, column), 1.0f);
  ASSERT_TRUE(ego.WorldToPixel(Eigen::Vector2d(0.5, 0.0), &row, &column));
  EXPECT_EQ(ego.at(EgoImage::kTrajectory, row, column), 1.0f);
}

}  // namespace
}  // namespace rackscan::navigation
