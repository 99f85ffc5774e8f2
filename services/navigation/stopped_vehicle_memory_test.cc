#include "services/navigation/stopped_vehicle_memory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/kinematics/bicycle_model.h"
#include "services/navigation/vehicle_controller.h"

namespace rackscan::navigation {
namespace {

using ::testing::HasSubstr;
using ::testing::SizeIs;

DynamicVehicleEstimate VehicleAt(double x, double y, double vx, double vy) {
  DynamicVehicleEstimate v;
  v.position_world = Eigen::Vector2d(x, y);
  v.velocity_world = Eigen::Vector2d(vx, vy);
  v.length_m = 3.0;
  v.width_m = 1.2;
  return v;
}

TEST(StoppedVehicleMemoryTest, AVehicleThatStopsIsHeldWhereItWasLastReported) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  EXPECT_THAT(memory.Update({VehicleAt(5.0, 2.0, 0.5, 0.0)}, 0.0), SizeIs(1));
  const std::vector<DynamicVehicleEstimate> out = memory.Update({}, 0.1);
  ASSERT_THAT(out, SizeIs(1));
  EXPECT_TRUE(out[0].held);
  EXPECT_EQ(out[0].position_world, Eigen::Vector2d(5.0, 2.0));
  EXPECT_EQ(out[0].velocity_world, Eigen::Vector2d::Zero());
  EXPECT_EQ(out[0].length_m, 3.0);
  // Still held within hold_s of its last report, released after it.
  EXPECT_THAT(memory.Update({}, 20.0), SizeIs(1));
  EXPECT_THAT(memory.Update({}, 20.2), SizeIs(0));
}

TEST(StoppedVehicleMemoryTest, AVehicleLostAtSpeedDroveOnAndIsNotHeld) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  memory.Update({VehicleAt(5.0, 2.0, 1.8, 0.0)}, 0.0);
  EXPECT_THAT(memory.Update({}, 0.1), SizeIs(0));
}

TEST(StoppedVehicleMemoryTest, AHeldVehicleTrackedAgainIsReleased) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  memory.Update({VehicleAt(5.0, 2.0, 0.4, 0.0)}, 0.0);
  ASSERT_THAT(memory.Update({}, 0.1), SizeIs(1));
  // It drives off and is reported 1.5 m on: only the report is left.
  const std::vector<DynamicVehicleEstimate> out = memory.Update({VehicleAt(6.5, 2.0, 0.8, 0.0)}, 3.0);
  ASSERT_THAT(out, SizeIs(1));
  EXPECT_FALSE(out[0].held);
  EXPECT_EQ(memory.held(), 0u);
}

// Forklift A brakes and stands; B passes it at 2 m/s, 1.8 m away, and drives out of sight. A stays held.
TEST(StoppedVehicleMemoryTest, AVehiclePassingAtSpeedDoesNotReleaseAHeldOne) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  memory.Update({VehicleAt(5.0, 0.0, 0.5, 0.0)}, 0.0);
  ASSERT_THAT(memory.Update({}, 0.1), SizeIs(1));
  const std::vector<DynamicVehicleEstimate> passing = memory.Update({VehicleAt(5.0, 1.8, 2.0, 0.0)}, 0.2);
  EXPECT_THAT(passing, SizeIs(2));
  EXPECT_EQ(memory.held(), 1u);
  const std::vector<DynamicVehicleEstimate> after = memory.Update({}, 0.3);
  ASSERT_THAT(after, SizeIs(1));
  EXPECT_TRUE(after[0].held);
  EXPECT_EQ(after[0].position_world, Eigen::Vector2d(5.0, 0.0));
}

TEST(StoppedVehicleMemoryTest, AVehicleStillReportedNearbyIsNotHeld) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  memory.Update({VehicleAt(5.0, 2.0, 0.4, 0.0)}, 0.0);
  // The track jumps 1 m (a refit), another vehicle 6 m away is reported too: nothing was lost.
  EXPECT_THAT(memory.Update({VehicleAt(6.0, 2.0, 0.4, 0.0), VehicleAt(11.0, 2.0, 0.4, 0.0)}, 0.1), SizeIs(2));
  EXPECT_EQ(memory.held(), 0u);
}

// The detector sometimes reports one tugger as two tracks 0.9 m apart; lost together, they are one vehicle.
TEST(StoppedVehicleMemoryTest, TwoTracksOfOneVehicleLostTogetherAreHeldOnce) {
  StoppedVehicleMemory memory{StoppedVehicleMemoryOptions()};
  memory.Update({VehicleAt(5.0, 2.0, 0.4, 0.0), VehicleAt(5.9, 2.0, 0.4, 0.0), VehicleAt(11.0, 2.0, 0.4, 0.0)}, 0.0);
  const std::vector<DynamicVehicleEstimate> out = memory.Update({}, 0.1);
  ASSERT_THAT(out, SizeIs(2));
  EXPECT_EQ(out[0].position_world, Eigen::Vector2d(5.9, 2.0));
  EXPECT_EQ(out[1].position_world, Eigen::Vector2d(11.0, 2.0));
}

TEST(StoppedVehicleMemoryTest, RejectsNonPositiveOptionsNamingTheField) {
  StoppedVehicleMemoryOptions options;
  EXPECT_TRUE(ValidateStoppedVehicleMemoryOptions(options).ok());
  options.hold_s = 0.0;
  const absl::Status status = ValidateStoppedVehicleMemoryOptions(options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("hold_s"));
  options = StoppedVehicleMemoryOptions();
  options.rematch_distance_m = std::nan("");
  EXPECT_THAT(ValidateStoppedVehicleMemoryOptions(options).message(), HasSubstr("rematch_distance_m"));
}

// The case found in the 3D evaluation: a forklift brakes to a halt 2 m ahead of the AGV to let it pass, and
// vehicle detection stops reporting it. Its forks lie under the obstacle band, so no obstacle point is there,
// and the controller must still refuse to drive into it.
TEST(StoppedVehicleMemoryTest, TheControllerStopsForAVehicleThatStoppedAndIsNoLongerReported) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(kinematics::BicycleModelParams());
  ASSERT_TRUE(model.ok());
  MovePlanner planner(MovePlannerOptions(), *model);
  SafetyMonitor safety(SafetyOptions(), *model);
  VehicleController controller("agv-1", VehicleControllerOptions(), &planner, &safety, nullptr);
  MoveRequestSpec request;
  request.metres = 3.0;
  controller.UpdateSensing(Pose2(), {}, 0.0, 0.0);
  ASSERT_TRUE(controller.Move(request).ok());
  // Crossing ahead from the right, braking: 2.8 m ahead, 1.2 m to the right at 0.4 m/s, then gone.
  controller.UpdateDynamicVehicles({VehicleAt(2.8, -1.2, 0.0, 0.4)}, 0.0);
  controller.UpdateDynamicVehicles({}, 0.1);
  for (int i = 1; i <= 10; ++i) {
    controller.UpdateSensing(Pose2(), {}, 0.0, 0.1 * i);
    const ControlOutput output = controller.Tick(0.1 * i);
    ASSERT_EQ(output.action, -1) << "tick " << i;
    EXPECT_THAT(output.safety_reason, HasSubstr("stopped vehicle"));
  }
  // Without the memory the same move drives on.
  VehicleControllerOptions forgetful;
  forgetful.stopped_vehicles.hold_s = 1e-6;
  VehicleController without("agv-1", forgetful, &planner, &safety, nullptr);
  without.UpdateSensing(Pose2(), {}, 0.0, 0.0);
  ASSERT_TRUE(without.Move(request).ok());
  without.UpdateDynamicVehicles({VehicleAt(2.8, -1.2, 0.0, 0.4)}, 0.0);
  without.UpdateDynamicVehicles({}, 0.1);
  without.UpdateSensing(Pose2(), {}, 0.0, 0.2);
  EXPECT_GE(without.Tick(0.2).action, 0);
}

}  // namespace
}  // namespace rackscan::navigation
