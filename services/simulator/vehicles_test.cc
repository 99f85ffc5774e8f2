#include "services/simulator/vehicles.h"

#include <cmath>

#include "gtest/gtest.h"

namespace rackscan::sim {
namespace {

TEST(FootprintTest, SeparatingAxisTestHandlesRotatedRectangles) {
  const Footprint a{{0.0, 0.0}, 2.0, 1.0, 0.0};
  EXPECT_TRUE(FootprintsOverlap(a, Footprint{{1.5, 0.0}, 1.2, 1.2, 0.0}));
  EXPECT_FALSE(FootprintsOverlap(a, Footprint{{1.7, 0.0}, 0.6, 0.6, 0.0}));
  // Diamonds (squares turned 45 deg): the first passes the corner (1, 0.5) with its edge outside it, the
  // second covers the corner although its centre's bounding box test alone would not decide it.
  EXPECT_FALSE(FootprintsOverlap(a, Footprint{{1.5, 0.9}, 1.0, 1.0, M_PI_4}));
  EXPECT_TRUE(FootprintsOverlap(a, Footprint{{1.3, 0.8}, 1.0, 1.0, M_PI_4}));
}

TEST(TrafficTest, VehiclesFollowTheirRoutesAndYieldToAgvs) {
  auto warehouse = GenerateWarehouse(6, WarehousePreset::kMedium);
  ASSERT_TRUE(warehouse.ok());
  auto traffic = Traffic::Create(*warehouse, TrafficOptions{});
  ASSERT_TRUE(traffic.ok());
  const std::vector<VehicleState> before = traffic->States();
  ASSERT_EQ(before.size(), warehouse->vehicles.size());
  // A vehicle placed overlapping one with a lower id waits for it to drive out (TrafficTest below).
  const std::vector<Footprint> start = traffic->Footprints();
  std::vector<bool> waits(start.size(), false);
  for (size_t i = 0; i < start.size(); ++i) {
    for (size_t j = 0; j < i; ++j) waits[i] = waits[i] || FootprintsOverlap(start[i], start[j]);
  }
  for (int i = 0; i < 50; ++i) traffic->Step(i * 0.02, 0.02, {});
  const std::vector<VehicleState> after = traffic->States();
  for (size_t i = 0; i < after.size(); ++i) {
    if (waits[i]) continue;
    const double moved = std::hypot(after[i].pose.x_m - before[i].pose.x_m, after[i].pose.y_m - before[i].pose.y_m);
    EXPECT_GT(moved, 0.2) << after[i].id;
    EXPECT_GT(after[i].velocity_mps.norm(), 0.0);
  }
  // An AGV right in front of vehicle 0 holds it.
  const VehicleState& v = after[0];
  const Footprint agv{Eigen::Vector2d(v.pose.x_m, v.pose.y_m) +
                          (0.5 * v.size_m.x() + 0.8) * Eigen::Vector2d(std::cos(v.pose.yaw_rad), std::sin(v.pose.yaw_rad)),
                      1.0, 1.0, v.pose.yaw_rad};
  const std::vector<Footprint> agvs = {agv};
  traffic->Step(1.0, 0.02, agvs);
  const VehicleState held = traffic->States()[0];
  EXPECT_EQ(held.velocity_mps.norm(), 0.0);
  EXPECT_DOUBLE_EQ(held.pose.x_m, v.pose.x_m);
  std::vector<ScenePrimitive> prims;
  traffic->AppendPrimitives(&prims);
  for (const ScenePrimitive& p : prims) EXPECT_EQ(p.kind, PrimitiveKind::kVehicle);
}

TEST(TrafficTest, AVehicleBrakesWithinItsLimitsForAnAgvInItsPathAndItsVelocityIsItsMotion) {
  auto warehouse = GenerateWarehouse(6, WarehousePreset::kMedium);
  ASSERT_TRUE(warehouse.ok());
  // The vehicle alone, so that it brakes for the AGV only.
  warehouse->vehicles.resize(1);
  const TrafficOptions options;
  auto traffic = Traffic::Create(*warehouse, options);
  ASSERT_TRUE(traffic.ok());
  constexpr double kDtS = 0.02;
  const VehicleState start = traffic->States()[0];
  ASSERT_GT(start.velocity_mps.norm(), 0.5);
  // An AGV standing 3 m ahead of the vehicle's front.
  const Eigen::Vector2d heading(std::cos(start.pose.yaw_rad), std::sin(start.pose.yaw_rad));
  const Footprint agv{Eigen::Vector2d(start.pose.x_m, start.pose.y_m) + (0.5 * start.size_m.x() + 3.5) * heading, 1.0,
                      1.0, start.pose.yaw_rad};
  const std::vector<Footprint> agvs = {agv};
  VehicleState previous = start;
  for (int i = 0; i < 150; ++i) {
    traffic->Step(i * kDtS, kDtS, agvs);
    const VehicleState now = traffic->States()[0];
    const double speed_change = std::abs(now.velocity_mps.norm() - previous.velocity_mps.norm());
    EXPECT_LE(speed_change, options.braking_mps2 * kDtS + 1e-9) << "step " << i;
    const double moved = std::hypot(now.pose.x_m - previous.pose.x_m, now.pose.y_m - previous.pose.y_m);
    EXPECT_NEAR(moved, now.velocity_mps.norm() * kDtS, 1e-3) << "step " << i;
    previous = now;
  }
  EXPECT_EQ(previous.velocity_mps.norm(), 0.0);
  const Footprint body{Eigen::Vector2d(previous.pose.x_m, previous.pose.y_m), previous.size_m.x(), previous.size_m.y(),
                       previous.pose.yaw_rad};
  EXPECT_FALSE(FootprintsOverlap(body, agv));
  const double front_gap_m = (agv.center_m - Eigen::Vector2d(previous.pose.x_m, previous.pose.y_m)).norm() -
                             0.5 * previous.size_m.x() - 0.5 * agv.length_m;
  EXPECT_GE(front_gap_m, options.stop_distance_m);
  EXPECT_LE(front_gap_m, options.yield_distance_m + 0.5);
}

// A truck about to turn a corner yields to an AGV standing round the corner, off its straight-ahead line: it
// looks along its route, not only along its heading (a tugger used to cut a corner into the AGV's side).
TEST(TrafficTest, AVehicleYieldsToAnAgvRoundTheCornerOfItsRoute) {
  Warehouse warehouse;
  warehouse.route_corner_radius_m = 2.0;
  VehicleScript script;
  script.id = 7;
  script.kind = VehicleKind::kTugger;
  script.size_m = Eigen::Vector3d(1.8, 0.95, 1.5);
  script.route_waypoints = {{0.0, 0.0}, {12.0, 0.0}, {12.0, 12.0}, {0.0, 12.0}};
  script.start_s_m = 6.0;  // at (6, 0), heading +x, the left turn at (12, 0) ahead
  script.base_speed_mps = 1.5;
  warehouse.vehicles = {script};
  auto traffic = Traffic::Create(warehouse, TrafficOptions{});
  ASSERT_TRUE(traffic.ok()) << traffic.status();
  // An AGV on the next leg, 3 m up from the corner: 2.4 m left of the truck's straight-ahead line.
  const Footprint agv{Eigen::Vector2d(12.0, 3.0), 2.0, 1.0, M_PI_2};
  const std::vector<Footprint> agvs = {agv};
  constexpr double kDtS = 0.02;
  for (int i = 0; i < 500; ++i) {
    traffic->Step(i * kDtS, kDtS, agvs);
    const VehicleState now = traffic->States()[0];
    const Footprint body{Eigen::Vector2d(now.pose.x_m, now.pose.y_m), now.size_m.x(), now.size_m.y(),
                         now.pose.yaw_rad};
    ASSERT_FALSE(FootprintsOverlap(body, agv)) << "step " << i;
    // It keeps the stop distance to the AGV along its route: the footprint 0.5 m ahead stays clear too.
    const Eigen::Vector2d ahead = Eigen::Vector2d(now.pose.x_m, now.pose.y_m) +
                                  0.5 * Eigen::Vector2d(std::cos(now.pose.yaw_rad), std::sin(now.pose.yaw_rad));
    EXPECT_FALSE(FootprintsOverlap(Footprint{ahead, now.size_m.x(), now.size_m.y(), now.pose.yaw_rad}, agv))
        << "step " << i;
  }
  EXPECT_EQ(traffic->States()[0].velocity_mps.norm(), 0.0);
  // It stopped at the start of the turn, about the yield distance short of the AGV along its route (3.2 m
  // centre to centre); looking along its heading only, it went on into the turn and stopped 2.4 m away.
  const VehicleState end = traffic->States()[0];
  EXPECT_GE((agv.center_m - Eigen::Vector2d(end.pose.x_m, end.pose.y_m)).norm(), 3.0);
}

// Crossing routes in a crowded warehouse: two vehicles that are apart never come to overlap (the generator may
// place two overlapping at the start; those part), and every vehicle still gets round.
TEST(TrafficTest, VehiclesYieldToEachOtherAndNeverDriveIntoOneAnother) {
  auto warehouse = GenerateWarehouse(6, WarehousePreset::kMedium);
  ASSERT_TRUE(warehouse.ok());
  ASSERT_GE(warehouse->vehicles.size(), 2u);
  auto traffic = Traffic::Create(*warehouse, TrafficOptions{});
  ASSERT_TRUE(traffic.ok());
  constexpr double kDtS = 0.02;
  std::vector<double> travelled_m(warehouse->vehicles.size(), 0.0);
  std::vector<VehicleState> previous = traffic->States();
  std::vector<Footprint> before = traffic->Footprints();
  for (int step = 0; step < 6000; ++step) {  // two simulated minutes
    traffic->Step(step * kDtS, kDtS, {});
    const std::vector<Footprint> footprints = traffic->Footprints();
    for (size_t i = 0; i < footprints.size(); ++i) {
      for (size_t j = i + 1; j < footprints.size(); ++j) {
        if (FootprintsOverlap(before[i], before[j])) continue;
        ASSERT_FALSE(FootprintsOverlap(footprints[i], footprints[j]))
            << "vehicles " << i << " and " << j << " drove into each other at t = " << step * kDtS;
      }
    }
    before = footprints;
    const std::vector<VehicleState> now = traffic->States();
    for (size_t i = 0; i < now.size(); ++i) {
      travelled_m[i] += std::hypot(now[i].pose.x_m - previous[i].pose.x_m, now[i].pose.y_m - previous[i].pose.y_m);
    }
    previous = now;
  }
  for (size_t i = 0; i < travelled_m.size(); ++i) EXPECT_GT(travelled_m[i], 20.0) << "vehicle " << i;
  // Those placed overlapping have parted.
  for (size_t i = 0; i < before.size(); ++i) {
    for (size_t j = i + 1; j < before.size(); ++j) {
      EXPECT_FALSE(FootprintsOverlap(before[i], before[j])) << "vehicles " << i << " and " << j << " still overlap";
    }
  }
}

// The generator draws starts at random along shared loops; in the eval's crowded scene (eight vehicles in the
// small warehouse) some seeds drew two almost on top of each other (seed 26: a forklift 0.1 m from another,
// driving out through it for 4 s). Placed, no two overlap, and none stands in the free space another keeps
// ahead of it, so every vehicle drives off at once.
TEST(TrafficTest, NoVehicleStartsInOrInTheWayOfAnother) {
  const TrafficOptions options;
  constexpr double kDtS = 0.02;
  int moved_starts = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    WarehouseOptions crowded = OptionsForPreset(WarehousePreset::kSmall);
    crowded.num_vehicles = 8;
    auto warehouse = GenerateWarehouse(seed, crowded);
    ASSERT_TRUE(warehouse.ok());
    auto traffic = Traffic::Create(*warehouse, options);
    ASSERT_TRUE(traffic.ok());
    const std::vector<Footprint> start = traffic->Footprints();
    for (size_t i = 0; i < start.size(); ++i) {
      for (size_t j = 0; j < i; ++j) {
        EXPECT_FALSE(FootprintsOverlap(start[i], start[j])) << "seed " << seed << ": vehicles " << j << " and " << i;
      }
    }
    const std::vector<VehicleState> before = traffic->States();
    traffic->Step(0.0, kDtS, {});
    const std::vector<VehicleState> after = traffic->States();
    for (size_t i = 0; i < after.size(); ++i) {
      EXPECT_GE(after[i].velocity_mps.norm(), before[i].velocity_mps.norm() - options.braking_mps2 * kDtS - 1e-9)
          << "seed " << seed << ": vehicle " << i << " brakes at the start";
    }
    // The drawn starts, for the count of those that had to move.
    std::vector<Footprint> drawn;
    for (const VehicleScript& script : warehouse->vehicles) {
      auto path = RoutePath::Create(script.route_waypoints, /*closed=*/true, warehouse->route_corner_radius_m);
      ASSERT_TRUE(path.ok());
      const Pose2 pose = path->PoseAt(script.start_s_m);
      drawn.push_back(Footprint{{pose.x_m, pose.y_m}, script.size_m.x(), script.size_m.y(), pose.yaw_rad});
    }
    for (size_t i = 0; i < start.size(); ++i) moved_starts += (start[i].center_m - drawn[i].center_m).norm() > 1e-9;
  }
  // The test means something only if some drawn starts were taken.
  EXPECT_GT(moved_starts, 0);
}

TEST(TrafficTest, RefusesNonPositiveAccelerationLimits) {
  auto warehouse = GenerateWarehouse(6, WarehousePreset::kMedium);
  ASSERT_TRUE(warehouse.ok());
  TrafficOptions options;
  options.braking_mps2 = 0.0;
  EXPECT_EQ(Traffic::Create(*warehouse, options).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::sim
