#ifndef RACKSCAN_SERVICES_SIMULATOR_CAMERA_AISLE_TEST_SCENE_H_
#define RACKSCAN_SERVICES_SIMULATOR_CAMERA_AISLE_TEST_SCENE_H_

// A small, self-contained warehouse scene for the camera renderer's tests, benchmark and demo images: pallet
// racks (blue uprights, orange beams) on both sides of each aisle, pallets with stacks of cardboard boxes on
// every level, yellow aisle lines on a concrete floor, block walls around, and optionally a forklift. It is NOT
// the simulator's world generator (services/simulator/world.h); it exists so the renderer can be tested alone.

#include <cstdint>

#include "common/geometry.h"
#include "services/simulator/scene.h"

namespace rackscan::sim {

struct AisleSceneOptions {
  int aisles = 1;                 // parallel aisles along +x; racks on both sides of each (back-to-back between)
  int bays_per_rack = 3;          // bays along the aisle
  int levels = 3;                 // storage levels: 0 is the floor, then one beam pair per further level
  double bay_length_m = 2.7;      // upright to upright along x
  double rack_depth_m = 1.1;      // front to back upright
  double aisle_width_m = 3.2;     // clear width between the rack fronts
  double level_height_m = 1.6;    // vertical beam pitch
  double fill_probability = 0.8;  // chance that a pallet position holds a pallet with boxes
  int max_box_layers = 2;         // box layers per pallet
  bool walls = true;
  bool forklift = false;          // a forklift (kVehicle, object_id 1) parked in the first aisle
  uint32_t seed = 1;
};

// Builds the scene. Boxes are kBox primitives with object_id 0, 1, 2, ... The first aisle's centre line is
// y = 0 and the racks start at x = 0; the floor extends 4 m beyond the racks on every side.
Scene MakeAisleScene(const AisleSceneOptions& options);

// world_from_camera for a camera at (x, y, z) metres looking horizontally along yaw (radians, from +x,
// counter-clockwise), pitched down by pitch_down_rad.
Rigid3 CameraPoseLookingAlong(double x_m, double y_m, double z_m, double yaw_rad, double pitch_down_rad = 0.0);

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_CAMERA_AISLE_TEST_SCENE_H_
