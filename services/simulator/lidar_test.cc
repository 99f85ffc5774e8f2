#include "services/simulator/lidar.h"

#include <cmath>

#include "gtest/gtest.h"
#include "services/simulator/world.h"

namespace rackscan::sim {
namespace {

// Distance from a world point to the surface of a cuboid (0 on the surface).
double DistanceToCuboidSurface(const Cuboid& c, const Eigen::Vector3d& p) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(c.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d local = r.transpose() * (p - c.center_m);
  const Eigen::Vector3d h = 0.5 * c.size_m;
  const Eigen::Vector3d q = local.cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

struct Fixture {
  Warehouse warehouse;
  SceneRayCaster caster;
  Pose2 pose;
};

Fixture MakeFixture() {
  auto w = GenerateWarehouse(4, WarehousePreset::kSmall);
  EXPECT_TRUE(w.ok());
  auto caster = SceneRayCaster::Create(w->static_scene);
  EXPECT_TRUE(caster.ok());
  // In aisle 2, looking along +x.
  const Pose2 pose{w->aisles[1].x_min_m + 2.0, w->aisles[1].center_y_m, 0.1};
  return Fixture{*w, *caster, pose};
}

ScenePrimitive EgoBody(const Pose2& pose) {
  ScenePrimitive body;
  body.cuboid.center_m = Eigen::Vector3d(pose.x_m + 0.4 * std::cos(pose.yaw_rad),
                                         pose.y_m + 0.4 * std::sin(pose.yaw_rad), 0.95);
  body.cuboid.size_m = Eigen::Vector3d(2.0, 1.0, 1.9);
  body.cuboid.yaw_rad = pose.yaw_rad;
  body.kind = PrimitiveKind::kVehicle;
  body.material = Material::kVehicle;
  body.object_id = kAgvIdBase + 1;
  return body;
}

TEST(LidarRigTest, ReturnsLieOnTheSceneSurfacesWithinTheNoise) {
  Fixture f = MakeFixture();
  LidarRigOptions options = DefaultAgvLidarRig();
  options.with_object_ids = true;
  const double sigma_m = options.sensors[0].range_noise_stddev_m;
  auto rig = LidarRig::Create(options);
  ASSERT_TRUE(rig.ok());
  const std::vector<ScenePrimitive> dynamic = {EgoBody(f.pose)};
  LidarScan scan;
  ASSERT_TRUE(rig->Scan(f.caster, dynamic, f.pose, kAgvIdBase + 1, 99, &scan).ok());
  EXPECT_EQ(scan.rays_cast, 2 * 64 * 1024);
  EXPECT_EQ(scan.cloud.frame, "base_link");
  ASSERT_GT(scan.cloud.size(), 60000u);
  ASSERT_EQ(scan.cloud.rings.size(), scan.cloud.size());
  ASSERT_EQ(scan.cloud.object_ids.size(), scan.cloud.size());
  const Rigid3 world_from_base = f.pose.ToRigid3();
  const auto& prims = f.warehouse.static_scene.primitives;
  int box_points = 0;
  for (size_t i = 0; i < scan.cloud.size(); i += 7) {
    const CloudPoint& cp = scan.cloud.points[i];
    const Eigen::Vector3d world = world_from_base * Eigen::Vector3d(cp.x, cp.y, cp.z);
    const int32_t target = scan.primitive_targets[i];
    ASSERT_NE(target, kHitNone);
    ASSERT_LT(target, static_cast<int32_t>(prims.size())) << "no return may come from the ego body";
    const double distance = target == kHitFloor ? std::abs(world.z()) : DistanceToCuboidSurface(prims[target].cuboid, world);
    // 5 sigma along the ray, plus float rounding of points tens of metres away.
    EXPECT_LT(distance, 5.0 * sigma_m + 1e-3) << "point " << i << " target " << target;
    if (target >= 0 && prims[target].kind == PrimitiveKind::kBox) {
      ++box_points;
      EXPECT_EQ(scan.cloud.object_ids[i], prims[target].object_id);
    }
    EXPECT_GE(cp.intensity, 0.0f);
    EXPECT_LE(cp.intensity, 1.0f);
  }
  EXPECT_GT(box_points, 100);
}

TEST(LidarRigTest, WithoutNoiseReturnsAreExact) {
  Fixture f = MakeFixture();
  LidarRigOptions options = DefaultAgvLidarRig();
  for (LidarSpec& s : options.sensors) {
    s.range_noise_stddev_m = 0.0;
    s.dropout_probability = 0.0;
  }
  auto rig = LidarRig::Create(options);
  ASSERT_TRUE(rig.ok());
  LidarScan scan;
  ASSERT_TRUE(rig->Scan(f.caster, {}, f.pose, -5, 1, &scan).ok());
  const Rigid3 world_from_base = f.pose.ToRigid3();
  const auto& prims = f.warehouse.static_scene.primitives;
  for (size_t i = 0; i < scan.cloud.size(); i += 5) {
    const CloudPoint& cp = scan.cloud.points[i];
    const Eigen::Vector3d world = world_from_base * Eigen::Vector3d(cp.x, cp.y, cp.z);
    const int32_t target = scan.primitive_targets[i];
    const double distance = target == kHitFloor ? std::abs(world.z()) : DistanceToCuboidSurface(prims[target].cuboid, world);
    ASSERT_LT(distance, 2e-4) << "point " << i;
  }
}

TEST(LidarRigTest, SameSeedGivesTheSameCloudAndDropoutsRemovePoints) {
  Fixture f = MakeFixture();
  auto rig = LidarRig::Create(DefaultAgvLidarRig());
  ASSERT_TRUE(rig.ok());
  LidarScan a, b, c;
  ASSERT_TRUE(rig->Scan(f.caster, {}, f.pose, -5, 42, &a).ok());
  ASSERT_TRUE(rig->Scan(f.caster, {}, f.pose, -5, 42, &b).ok());
  ASSERT_TRUE(rig->Scan(f.caster, {}, f.pose, -5, 43, &c).ok());
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  for (size_t i = 0; i < a.cloud.size(); ++i) ASSERT_EQ(a.cloud.points[i].x, b.cloud.points[i].x);
  EXPECT_NE(a.cloud.points[100].x, c.cloud.points[100].x);
  LidarRigOptions heavy = DefaultAgvLidarRig();
  for (LidarSpec& s : heavy.sensors) s.dropout_probability = 0.5;
  auto heavy_rig = LidarRig::Create(heavy);
  ASSERT_TRUE(heavy_rig.ok());
  LidarScan d;
  ASSERT_TRUE(heavy_rig->Scan(f.caster, {}, f.pose, -5, 42, &d).ok());
  EXPECT_NEAR(static_cast<double>(d.cloud.size()) / a.cloud.size(), 0.5 / 0.99, 0.03);
}

TEST(LidarRigTest, RejectsBadOptions) {
  LidarRigOptions options = DefaultAgvLidarRig();
  options.sensors[0].layers = 0;
  EXPECT_EQ(LidarRig::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = DefaultAgvLidarRig();
  options.sensors[1].dropout_probability = 2.0;
  EXPECT_FALSE(LidarRig::Create(options).ok());
  EXPECT_FALSE(LidarRig::Create(LidarRigOptions{}).ok());
}

}  // namespace
}  // namespace rackscan::sim
