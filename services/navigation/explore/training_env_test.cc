#include "services/navigation/explore/training_env.h"

#include <random>

#include <gtest/gtest.h>

namespace rackscan::navigation {
namespace {

constexpr uint64_t kSeed = 4242;

TrainingEnv MakeEnv(const TrainingEnvOptions& options = {}) {
  absl::StatusOr<TrainingEnv> env = TrainingEnv::Create(options);
  EXPECT_TRUE(env.ok()) << env.status();
  return *std::move(env);
}

TEST(TrainingEnvTest, SameSeedGivesTheSameEpisode) {
  TrainingEnv a = MakeEnv();
  TrainingEnv b = MakeEnv();
  ASSERT_TRUE(a.Reset(kSeed).ok());
  ASSERT_TRUE(b.Reset(kSeed).ok());
  EXPECT_EQ(a.warehouse().occupied, b.warehouse().occupied);
  std::mt19937_64 rng(7);
  for (int i = 0; i < 100 && a.running(); ++i) {
    const int action = std::uniform_int_distribution<int>(0, 14)(rng);
    absl::StatusOr<StepResult> ra = a.Step(action);
    absl::StatusOr<StepResult> rb = b.Step(action);
    ASSERT_TRUE(ra.ok() && rb.ok());
    EXPECT_EQ(ra->reward, rb->reward);
    EXPECT_EQ(ra->done, rb->done);
    EXPECT_EQ(a.pose().x_m, b.pose().x_m);
    EXPECT_EQ(a.pose().yaw_rad, b.pose().yaw_rad);
  }
  EXPECT_EQ(a.Observe().data(), b.Observe().data());
}

TEST(TrainingEnvTest, DifferentSeedsGiveDifferentWarehouses) {
  absl::StatusOr<Warehouse2d> a = GenerateWarehouse2d(1001, WarehouseGenOptions());
  absl::StatusOr<Warehouse2d> b = GenerateWarehouse2d(1002, WarehouseGenOptions());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_FALSE(a->width_cells == b->width_cells && a->height_cells == b->height_cells && a->occupied == b->occupied);
  EXPECT_GT(a->faces.size(), 0u);
  EXPECT_GE(a->uncertain_areas.size(), 2u);
}

TEST(TrainingEnvTest, CollisionEndsTheEpisodeWithThePenalty) {
  TrainingEnvOptions options;
  options.max_episode_steps = 5000;
  TrainingEnv env = MakeEnv(options);
  ASSERT_TRUE(env.Reset(kSeed).ok());
  StepResult last;
  while (env.running()) {
    absl::StatusOr<StepResult> step = env.Step(static_cast<int>(kinematics::DiscreteAction::kForwardStraightFast));
    ASSERT_TRUE(step.ok()) << step.status();
    last = *step;
  }
  // Driving straight in a closed hall must end against something.
  EXPECT_TRUE(last.collision);
  EXPECT_TRUE(last.done);
  EXPECT_EQ(env.collisions(), 1);
  EXPECT_LE(last.reward, options.reward_collision + options.reward_per_step + 1e-9 +
                             options.reward_per_face_segment * last.new_faces);
  EXPECT_TRUE(env.InCollision(env.pose()));
  EXPECT_EQ(env.Step(0).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST(TrainingEnvTest, RewardsCountEachFaceSegmentOnce) {
  TrainingEnvOptions options;
  options.max_episode_steps = 600;
  TrainingEnv env = MakeEnv(options);
  int rewarded_total = 0;
  std::mt19937_64 rng(3);
  // Several random-walk episodes (forward actions only, so the walk wanders and revisits).
  for (uint64_t seed = kSeed; seed < kSeed + 10; ++seed) {
    ASSERT_TRUE(env.Reset(seed).ok());
    const int initially_seen = env.faces_seen();
    int rewarded_faces = 0;
    int rewarded_areas = 0;
    while (env.running()) {
      absl::StatusOr<StepResult> step = env.Step(std::uniform_int_distribution<int>(0, 6)(rng));
      ASSERT_TRUE(step.ok());
      const double expected = options.reward_per_step + options.reward_per_face_segment * step->new_faces +
                              options.reward_uncertain_area * step->resolved +
                              (step->near_miss ? options.reward_near_miss : 0.0) +
                              (step->collision ? options.reward_collision : 0.0);
      EXPECT_NEAR(step->reward, expected, 1e-9);
      rewarded_faces += step->new_faces;
      rewarded_areas += step->resolved;
    }
    EXPECT_EQ(initially_seen + rewarded_faces, env.faces_seen());
    EXPECT_LE(env.faces_seen(), static_cast<int>(env.warehouse().faces.size()));
    EXPECT_LE(rewarded_areas, static_cast<int>(env.warehouse().uncertain_areas.size()));
    rewarded_total += rewarded_faces;
  }
  EXPECT_GT(rewarded_total, 0);
}

TEST(TrainingEnvTest, EgoImageShowsTheGridAreasAndTrajectory) {
  TrainingEnv env = MakeEnv();
  ASSERT_TRUE(env.Reset(kSeed).ok());
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(env.Step(0).ok());
  const EgoImage image = env.Observe();
  const int size = image.options().size_px;
  int obstacles = 0;
  for (int row = 0; row < size; ++row) {
    for (int column = 0; column < size; ++column) {
      const bool occupied = env.warehouse().IsOccupied(image.PixelToWorld(row, column));
      EXPECT_EQ(image.at(EgoImage::kObstacles, row, column) > 0.5f, occupied) << row << "," << column;
      obstacles += occupied ? 1 : 0;
    }
  }
  EXPECT_GT(obstacles, 0);
  // The vehicle's own position is on its trajectory (the centre pixel or, by rounding, a neighbour).
  float centre = 0.0f;
  for (int dr = -1; dr <= 0; ++dr) {
    for (int dc = -1; dc <= 0; ++dc) centre = std::max(centre, image.at(EgoImage::kTrajectory, size / 2 + dr, size / 2 + dc));
  }
  EXPECT_EQ(centre, 1.0f);
  // Every unresolved area centre inside the image is drawn.
  for (const UncertainArea& area : env.warehouse().uncertain_areas) {
    int row = 0;
    int column = 0;
    if (image.WorldToPixel(area.center, &row, &column) &&
        (area.center - Eigen::Vector2d(env.pose().x_m, env.pose().y_m)).norm() > env.options().reach_radius_m) {
      EXPECT_EQ(image.at(EgoImage::kExploreAreas, row, column), 1.0f);
    }
  }
}

TEST(TrainingEnvTest, BadInputsAreInvalidArgument) {
  TrainingEnvOptions bad_step;
  bad_step.control_step_s = 0.0;
  EXPECT_EQ(TrainingEnv::Create(bad_step).status().code(), absl::StatusCode::kInvalidArgument);
  WarehouseGenOptions bad_rows;
  bad_rows.min_rack_rows = 5;
  bad_rows.max_rack_rows = 2;
  EXPECT_EQ(GenerateWarehouse2d(1, bad_rows).status().code(), absl::StatusCode::kInvalidArgument);
  WarehouseGenOptions bad_aisle;
  bad_aisle.min_aisle_width_m = std::nan("");
  EXPECT_EQ(GenerateWarehouse2d(1, bad_aisle).status().code(), absl::StatusCode::kInvalidArgument);
  TrainingEnvOptions cells_finer_than_the_bounds_lattice;
  cells_finer_than_the_bounds_lattice.warehouse.cell_size_m = 0.05;  // bounds pixels stay 0.125 m
  EXPECT_EQ(TrainingEnv::Create(cells_finer_than_the_bounds_lattice).status().code(),
            absl::StatusCode::kInvalidArgument);
  TrainingEnv env = MakeEnv();
  EXPECT_EQ(env.Step(0).status().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(env.Reset(kSeed).ok());
  EXPECT_EQ(env.Step(15).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(env.Step(-1).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::navigation
