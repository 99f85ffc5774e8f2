#include "services/simulator/ray_caster.h"

#include <cmath>
#include <limits>
#include <random>

#include "gtest/gtest.h"
#include "services/simulator/world.h"

namespace rackscan::sim {
namespace {

// Brute-force reference: exact slab test against every cuboid (in its yawed frame) and the floor.
double ReferenceRange(const Scene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d_unnormalized,
                      double max_range_m, int32_t* target) {
  const Eigen::Vector3d d = d_unnormalized.normalized();
  double best = max_range_m;
  *target = kHitNone;
  if (d.z() < 0.0 && o.z() > 0.0) {
    const double t = -o.z() / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (t < best && p.x() >= scene.floor_min_m.x() && p.x() <= scene.floor_max_m.x() &&
        p.y() >= scene.floor_min_m.y() && p.y() <= scene.floor_max_m.y()) {
      best = t;
      *target = kHitFloor;
    }
  }
  for (size_t i = 0; i < scene.primitives.size(); ++i) {
    const Cuboid& c = scene.primitives[i].cuboid;
    const Eigen::Matrix3d r = Eigen::AngleAxisd(c.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d lo = r.transpose() * (o - c.center_m);
    const Eigen::Vector3d ld = r.transpose() * d;
    double t0 = 0.0;
    double t1 = std::numeric_limits<double>::infinity();
    bool miss = false;
    for (int a = 0; a < 3; ++a) {
      const double h = 0.5 * c.size_m[a];
      if (std::abs(ld[a]) < 1e-15) {
        if (std::abs(lo[a]) > h) miss = true;
        continue;
      }
      double ta = (-h - lo[a]) / ld[a];
      double tb = (h - lo[a]) / ld[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (!miss && t0 <= t1 && t0 < best) {
      best = t0;
      *target = static_cast<int32_t>(i);
    }
  }
  return best;
}

Scene OneBoxScene() {
  Scene scene;
  scene.floor_min_m = Eigen::Vector2d(-10, -10);
  scene.floor_max_m = Eigen::Vector2d(10, 10);
  ScenePrimitive box;
  box.cuboid.center_m = Eigen::Vector3d(5.0, 0.0, 1.0);
  box.cuboid.size_m = Eigen::Vector3d(1.0, 2.0, 2.0);
  box.cuboid.yaw_rad = M_PI_4;
  scene.primitives.push_back(box);
  return scene;
}

TEST(SceneRayCasterTest, HitsAYawedBoxAndTheFloorAtTheExactRange) {
  const Scene scene = OneBoxScene();
  auto caster = SceneRayCaster::Create(scene);
  ASSERT_TRUE(caster.ok()) << caster.status();
  RayCastScratch scratch;
  const RayHit box_hit = caster->CastRay({0, 0, 1}, {1, 0, 0}, 100.0, {}, &scratch);
  ASSERT_EQ(box_hit.target, 0);
  // The yawed box's corner-to-centre extent along x: hx cos45 + hy sin45 projected... compare with reference.
  int32_t ref_target = 0;
  EXPECT_NEAR(box_hit.range_m, ReferenceRange(scene, {0, 0, 1}, {1, 0, 0}, 100.0, &ref_target), 1e-9);
  const RayHit floor_hit = caster->CastRay({0, 0, 2}, {0, 1, -1}, 100.0, {}, &scratch);
  EXPECT_EQ(floor_hit.target, kHitFloor);
  EXPECT_NEAR(floor_hit.range_m, 2.0 * std::sqrt(2.0), 1e-9);
  const RayHit miss = caster->CastRay({0, 0, 1}, {0, 0, 1}, 100.0, {}, &scratch);
  EXPECT_EQ(miss.target, kHitNone);
}

TEST(SceneRayCasterTest, DynamicPrimitivesOccludeStaticOnes) {
  auto caster = SceneRayCaster::Create(OneBoxScene());
  ASSERT_TRUE(caster.ok());
  ScenePrimitive vehicle;
  vehicle.cuboid.center_m = Eigen::Vector3d(2.0, 0.0, 0.5);
  vehicle.cuboid.size_m = Eigen::Vector3d(1.0, 1.0, 1.0);
  RayCastScratch scratch;
  const std::vector<ScenePrimitive> dynamic = {vehicle};
  const RayHit hit = caster->CastRay({0, 0, 0.5}, {1, 0, 0}, 100.0, dynamic, &scratch);
  EXPECT_EQ(hit.target, 1);  // num_static (1) + index 0
  EXPECT_NEAR(hit.range_m, 1.5, 1e-9);
}

TEST(SceneRayCasterTest, AgreesWithBruteForceInAGeneratedWarehouse) {
  auto warehouse = GenerateWarehouse(21, WarehousePreset::kSmall);
  ASSERT_TRUE(warehouse.ok());
  const Scene& scene = warehouse->static_scene;
  auto caster = SceneRayCaster::Create(scene);
  ASSERT_TRUE(caster.ok());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ux(scene.floor_min_m.x(), scene.floor_max_m.x());
  std::uniform_real_distribution<double> uy(scene.floor_min_m.y(), scene.floor_max_m.y());
  std::uniform_real_distribution<double> uz(0.2, 3.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  RayCastScratch scratch;
  int hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d o(ux(rng), uy(rng), uz(rng));
    const Eigen::Vector3d d(n01(rng), n01(rng), 0.4 * n01(rng));
    int32_t ref_target = kHitNone;
    const double ref = ReferenceRange(scene, o, d, 120.0, &ref_target);
    const RayHit hit = caster->CastRay(o, d, 120.0, {}, &scratch);
    if (ref_target == kHitNone) {
      EXPECT_EQ(hit.target, kHitNone) << i;
      continue;
    }
    ++hits;
    ASSERT_NE(hit.target, kHitNone) << "ray " << i;
    EXPECT_NEAR(hit.range_m, ref, 1e-6) << "ray " << i;
  }
  EXPECT_GT(hits, 2500);
}

TEST(SceneRayCasterTest, RejectsBadScenes) {
  Scene scene;
  EXPECT_EQ(SceneRayCaster::Create(scene).status().code(), absl::StatusCode::kInvalidArgument);
  scene = OneBoxScene();
  scene.primitives[0].cuboid.size_m.x() = std::nan("");
  EXPECT_EQ(SceneRayCaster::Create(scene).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(SceneRayCaster::Create(OneBoxScene(), RayCasterOptions{0.0}).ok());
}

}  // namespace
}  // namespace rackscan::sim
