#include "services/simulator/simulator.h"

#include <cmath>

#include "gtest/gtest.h"
#include "opencv2/core.hpp"

namespace rackscan::sim {
namespace {

SimulatorOptions QuietSmallWorld(uint64_t seed) {
  SimulatorOptions options;
  options.seed = seed;
  options.warehouse = WarehousePreset::kSmall;
  WarehouseOptions w = OptionsForPreset(WarehousePreset::kSmall);
  w.num_vehicles = 0;
  options.warehouse_options = w;
  return options;
}

TEST(SimulatorTest, SameSeedGivesTheSameFrames) {
  SimulatorOptions options;
  options.seed = 17;
  auto a = Simulator::Create(options);
  auto b = Simulator::Create(options);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok());
  auto frames_a = (*a)->Step(0.3);
  auto frames_b = (*b)->Step(0.3);
  ASSERT_TRUE(frames_a.ok()) << frames_a.status();
  ASSERT_TRUE(frames_b.ok());
  ASSERT_EQ(frames_a->size(), 3u);
  ASSERT_EQ(frames_a->size(), frames_b->size());
  for (size_t i = 0; i < frames_a->size(); ++i) {
    const SensorFrame& fa = (*frames_a)[i];
    const SensorFrame& fb = (*frames_b)[i];
    ASSERT_TRUE(fa.has_image && fa.has_lidar);
    EXPECT_EQ(cv::norm(fa.image_bgr, fb.image_bgr, cv::NORM_L1), 0.0);
    ASSERT_EQ(fa.lidar.size(), fb.lidar.size());
    for (size_t p = 0; p < fa.lidar.size(); p += 97) EXPECT_EQ(fa.lidar.points[p].x, fb.lidar.points[p].x);
    EXPECT_EQ(fa.localization_pose.x_m, fb.localization_pose.x_m);
    EXPECT_EQ(FrameGroundTruthToJson(fa, options).dump(), FrameGroundTruthToJson(fb, options).dump());
  }
  SimulatorOptions other = options;
  other.seed = 18;
  auto c = Simulator::Create(other);
  ASSERT_TRUE(c.ok());
  auto frames_c = (*c)->Step(0.1);
  ASSERT_TRUE(frames_c.ok());
  EXPECT_NE(cv::norm((*frames_a)[0].image_bgr, (*frames_c)[0].image_bgr, cv::NORM_L1), 0.0);
}

TEST(SimulatorTest, CollisionWithARackStopsTheVehicleBeforeItPassesThrough) {
  SimulatorOptions options = QuietSmallWorld(3);
  options.camera_rate_hz = 0.0;
  options.lidar_rate_hz = 0.0;
  auto sim = Simulator::Create(options);
  ASSERT_TRUE(sim.ok()) << sim.status();
  const Aisle& aisle = (*sim)->warehouse().aisles[0];
  const double rack_face_y = aisle.center_y_m + 0.5 * aisle.width_m;
  // Facing the rack (+y) in the middle of aisle 1; the body front is 1.4 m ahead of base_link.
  const Pose2 start{aisle.x_min_m + 4.0, aisle.center_y_m - 0.3, M_PI_2};
  ASSERT_TRUE((*sim)->SetPose("agv-1", start).ok());
  ASSERT_TRUE((*sim)->SetDriveCommand("agv-1", kinematics::DriveCommand{0.5, 0.0}).ok());
  ASSERT_TRUE((*sim)->Step(6.0).ok());
  auto state = (*sim)->agv_state("agv-1");
  ASSERT_TRUE(state.ok());
  EXPECT_TRUE(state->blocked);
  EXPECT_EQ(state->command.speed_mps, 0.0);
  const double front_y = state->pose.y_m + (*sim)->options().body.center_x_m + 0.5 * (*sim)->options().body.length_m;
  EXPECT_LE(front_y, rack_face_y + 0.03);  // boxes at the front edge overhang the face by 2 cm
  EXPECT_GT(front_y, rack_face_y - 0.2);
  ASSERT_EQ((*sim)->collisions().size(), 1u);
  const CollisionEvent& event = (*sim)->collisions()[0];
  EXPECT_EQ(event.agv_id, "agv-1");
  EXPECT_TRUE(event.target == CollisionTarget::kStatic || event.target == CollisionTarget::kBox);
  // Backing off works again.
  ASSERT_TRUE((*sim)->SetAction("agv-1", static_cast<int>(kinematics::DiscreteAction::kBackwardStraight)).ok());
  ASSERT_TRUE((*sim)->Step(1.0).ok());
  state = (*sim)->agv_state("agv-1");
  EXPECT_FALSE(state->blocked);
  EXPECT_LT(state->pose.y_m + 1.4, front_y - 0.2);
}

TEST(SimulatorTest, CollidingAgvsStopEachOther) {
  SimulatorOptions options = QuietSmallWorld(5);
  options.num_agvs = 2;
  options.camera_rate_hz = 0.0;
  options.lidar_rate_hz = 0.0;
  auto sim = Simulator::Create(options);
  ASSERT_TRUE(sim.ok()) << sim.status();
  const Aisle& aisle = (*sim)->warehouse().aisles[1];
  ASSERT_TRUE((*sim)->SetPose("agv-1", Pose2{aisle.x_min_m + 2.0, aisle.center_y_m, 0.0}).ok());
  ASSERT_TRUE((*sim)->SetPose("agv-2", Pose2{aisle.x_min_m + 8.0, aisle.center_y_m, M_PI}).ok());
  ASSERT_TRUE((*sim)->SetDriveCommand("agv-1", {0.5, 0.0}).ok());
  ASSERT_TRUE((*sim)->SetDriveCommand("agv-2", {0.5, 0.0}).ok());
  ASSERT_TRUE((*sim)->Step(10.0).ok());
  auto a = (*sim)->agv_state("agv-1");
  auto b = (*sim)->agv_state("agv-2");
  EXPECT_TRUE(a->blocked && b->blocked);
  // Front to front: the bodies (front 1.4 m ahead of base_link) touch but do not overlap.
  const double gap = (b->pose.x_m - 1.4) - (a->pose.x_m + 1.4);
  EXPECT_GE(gap, 0.0);
  EXPECT_LT(gap, 0.05);
  ASSERT_GE((*sim)->collisions().size(), 1u);
  EXPECT_EQ((*sim)->collisions()[0].target, CollisionTarget::kAgv);
  // The first to touch drove into the other while it still drove at 0.5 m/s.
  EXPECT_DOUBLE_EQ((*sim)->collisions()[0].target_speed_mps, 0.5);
}

TEST(SimulatorTest, ProjectedBoxCuboidsMatchTheRenderedBoxes) {
  SimulatorOptions options = QuietSmallWorld(9);
  options.lidar_rate_hz = 0.0;
  auto sim = Simulator::Create(options);
  ASSERT_TRUE(sim.ok());
  int exact = 0;
  int contained = 0;
  // Views along aisles 1..3, turned towards either rack row.
  for (const Aisle& aisle : (*sim)->warehouse().aisles) {
  for (double along_m : {1.0, 3.5, 6.0, 8.5}) {
    for (double yaw : {0.6, -0.6}) {
      if ((aisle.aisle == 1 && yaw < 0) || (aisle.aisle == 3 && yaw > 0)) continue;  // facing a wall
      ASSERT_TRUE((*sim)->SetPose("agv-1", Pose2{aisle.x_min_m + along_m, aisle.center_y_m, yaw}).ok());
      auto frame = (*sim)->CaptureFrame("agv-1");
      ASSERT_TRUE(frame.ok()) << frame.status();
      ASSERT_TRUE(frame->has_image);
      const Rigid3 camera_from_world = frame->camera.world_from_camera.inverse();
      for (const VisibleBox& visible : frame->truth.visible_boxes) {
        const BoxTruth& box = (*sim)->warehouse().boxes[static_cast<size_t>(visible.box_id - 1)];
        ASSERT_EQ(box.id, visible.box_id);
        const Eigen::Matrix3d r = Eigen::AngleAxisd(box.cuboid.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
        bool in_front = true;
        for (int corner = 0; corner < 8; ++corner) {
          const Eigen::Vector3d local(((corner & 1) ? 0.5 : -0.5) * box.cuboid.size_m.x(),
                                      ((corner & 2) ? 0.5 : -0.5) * box.cuboid.size_m.y(),
                                      ((corner & 4) ? 0.5 : -0.5) * box.cuboid.size_m.z());
          const Eigen::Vector3d in_camera = camera_from_world * (box.cuboid.center_m + r * local);
          in_front = in_front && in_camera.z() > 0.05;
          const Eigen::Vector2d uv = frame->camera.Project(in_camera);
          lo = lo.cwiseMin(uv);
          hi = hi.cwiseMax(uv);
        }
        if (!in_front) continue;  // the cuboid crosses the camera plane: its projection is unbounded
        // Every visible box lies within its projected cuboid (1 px for rasterisation at the silhouette).
        EXPECT_GE(visible.x_min, lo.x() - 1.0) << "box " << box.id;
        EXPECT_LE(visible.x_max, hi.x() + 1.0) << "box " << box.id;
        EXPECT_GE(visible.y_min, lo.y() - 1.0) << "box " << box.id;
        EXPECT_LE(visible.y_max, hi.y() + 1.0) << "box " << box.id;
        ++contained;
        const bool inside_image = lo.x() > 0 && lo.y() > 0 && hi.x() < frame->camera.width - 1 &&
                                  hi.y() < frame->camera.height - 1;
        if (visible.visible_fraction < 0.999 || !inside_image || visible.visible_pixels < 200) continue;
        // Fully visible: the 2D ground truth is the projected cuboid.
        EXPECT_NEAR(visible.x_min, lo.x(), 1.0) << "box " << box.id;
        EXPECT_NEAR(visible.x_max, hi.x(), 1.0) << "box " << box.id;
        EXPECT_NEAR(visible.y_min, lo.y(), 1.0) << "box " << box.id;
        EXPECT_NEAR(visible.y_max, hi.y(), 1.0) << "box " << box.id;
        ++exact;
      }
    }
  }
  }
  EXPECT_GE(contained, 30);
  EXPECT_GE(exact, 3);
}

TEST(SimulatorTest, ScriptedSweepDrivesWithoutCollisions) {
  // Without traffic in both presets, and in the small one with its forklift and tugger.
  for (int run = 0; run < 3; ++run) {
  const WarehousePreset preset = run == 1 ? WarehousePreset::kMedium : WarehousePreset::kSmall;
  SimulatorOptions options;
  options.seed = 2;
  options.warehouse = preset;
  WarehouseOptions w = OptionsForPreset(preset);
  if (run < 2) w.num_vehicles = 0;
  options.warehouse_options = w;
  options.num_agvs = 2;
  options.camera_rate_hz = 0.0;
  options.lidar_rate_hz = 0.0;
  auto sim = Simulator::Create(options);
  ASSERT_TRUE(sim.ok()) << sim.status();
  ASSERT_TRUE((*sim)->Step(240.0).ok());
  EXPECT_TRUE((*sim)->collisions().empty()) << CollisionTargetName((*sim)->collisions()[0].target) << " at "
                                            << (*sim)->collisions()[0].pose.x_m << ", "
                                            << (*sim)->collisions()[0].pose.y_m;
  for (const std::string& id : (*sim)->agv_ids()) {
    auto state = (*sim)->agv_state(id);
    EXPECT_GT(state->odometry_m, 80.0) << id << " in run " << run;
  }
  }
}

TEST(SimulatorTest, FramesCarrySensorsLocalizationAndGroundTruth) {
  SimulatorOptions options;
  options.seed = 4;
  auto sim = Simulator::Create(options);
  ASSERT_TRUE(sim.ok());
  auto frames = (*sim)->Step(1.0);
  ASSERT_TRUE(frames.ok());
  ASSERT_EQ(frames->size(), 10u);
  double max_error_m = 0.0;
  double sum_error_m = 0.0;
  for (const SensorFrame& f : *frames) {
    EXPECT_EQ(f.vehicle_id, "agv-1");
    EXPECT_EQ(f.image_bgr.type(), CV_8UC3);
    EXPECT_EQ(f.image_bgr.cols, 640);
    EXPECT_NEAR(f.camera.fx, 320.0, 1e-9);
    EXPECT_GT(f.lidar.size(), 50000u);
    const double error = std::hypot(f.localization_pose.x_m - f.true_pose.x_m, f.localization_pose.y_m - f.true_pose.y_m);
    max_error_m = std::max(max_error_m, error);
    sum_error_m += error;
    EXPECT_EQ(f.truth.vehicles.size(), (*sim)->warehouse().vehicles.size());
  }
  EXPECT_GT(sum_error_m, 0.0);
  EXPECT_LT(max_error_m, 0.1);
  EXPECT_NEAR((*frames)[9].stamp_s, 1.0, 1e-9);
  const nlohmann::json truth = FrameGroundTruthToJson(frames->back(), options);
  EXPECT_TRUE(truth.contains("visible_boxes"));
  EXPECT_EQ(truth["camera"]["width"], 640);
  EXPECT_EQ(truth["lidar"]["sensors"].size(), 2u);
}

TEST(SimulatorTest, RejectsBadCommandsAndUnknownVehicles) {
  auto sim = Simulator::Create(QuietSmallWorld(1));
  ASSERT_TRUE(sim.ok());
  EXPECT_EQ((*sim)->SetAction("agv-1", 15).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*sim)->SetDriveCommand("agv-1", {0.3, 1.2}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*sim)->SetAction("agv-9", 0).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ((*sim)->Step(-1.0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*sim)->SetPose("agv-1", Pose2{-5.0, -5.0, 0.0}).code(), absl::StatusCode::kInvalidArgument);
  SimulatorOptions bad;
  bad.num_agvs = 0;
  EXPECT_FALSE(Simulator::Create(bad).ok());
}

}  // namespace
}  // namespace rackscan::sim
