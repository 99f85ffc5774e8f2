#ifndef RACKSCAN_SERVICES_SIMULATOR_SCENE_H_
#define RACKSCAN_SERVICES_SIMULATOR_SCENE_H_

// The renderable, ray-castable description of the simulated world at one instant: a floor plane at z = 0
// and a list of oriented cuboids. The world generator (world.h) produces it; the camera renderer and the
// lidar ray caster consume it. Nothing here knows about gRPC.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"

namespace rackscan::sim {

// What a surface is made of; the renderer picks shading and texture from it, the lidar its reflectivity.
enum class Material : uint8_t {
  kFloor,
  kFloorMark,
  kWall,
  kRackUpright,
  kRackBeam,
  kCardboard,
  kPallet,
  kVehicle,
  kClutter,
};

// What a primitive belongs to, for ground truth.
enum class PrimitiveKind : uint8_t {
  kStatic,   // walls, racks, floor marks, pallets, clutter, static obstacles
  kBox,      // a counted cardboard box; object_id is the box id
  kVehicle,  // another moving vehicle; object_id is the vehicle id
};

struct ScenePrimitive {
  Cuboid cuboid;  // world frame, z up; cuboid.center_m.z is the centre height
  Material material = Material::kClutter;
  PrimitiveKind kind = PrimitiveKind::kStatic;
  // The box id or vehicle id for kBox / kVehicle, -1 otherwise.
  int32_t object_id = -1;
  // Linear RGB in 0..1 before lighting.
  Eigen::Vector3f base_color = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  // Seeds the per-primitive texture variation (tape, labels, wood grain) so renders are reproducible.
  uint32_t appearance_seed = 0;
};

struct Scene {
  // Floor is the plane z = 0 over [floor_min, floor_max] in x and y; walls are primitives.
  Eigen::Vector2d floor_min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d floor_max_m = Eigen::Vector2d::Zero();
  std::vector<ScenePrimitive> primitives;
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_SCENE_H_
