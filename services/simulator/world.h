#ifndef RACKSCAN_SERVICES_SIMULATOR_WORLD_H_
#define RACKSCAN_SERVICES_SIMULATOR_WORLD_H_

// The procedural warehouse: a deterministic function of (seed, options). Layout, in the world ("map") frame,
// z up, metres:
//
//   y ^  wall
//     |  side lane (a cart drives here, hidden behind the low pallet row)
//     |  low pallet row (floor stacks about 1.1 m high)
//     |  aisle 1 | rack row 1 | aisle 2 | rack row 2 | ... | rack row R | aisle R+1
//     |  obstacle band (building columns, clutter)
//     +--------------------------------------------------------------------> x
//        front cross aisle  | bays 1..B along +x |  back cross aisle        wall
//
// Rack rows run along +x. Each row has B bays of `bay_width_m` and L levels (level 1 on the floor); every
// bay/level is one location with the code "A<aisle>-R<rack>-L<level>-B<bin>" (e.g. "A02-R02-L3-B05"), where
// rack = the row number 1..R, aisle = the aisle on the row's -y face (= rack number), level 1..L from the
// floor up and bin = the bay number 1..B along +x. Each location holds `slots_per_bay` pallet slots; a slot
// is empty or holds a pallet with one or more cardboard boxes (centred, pushed deep to the back, or flush
// with the front edge). Box ids are 1..N; other vehicles have ids kVehicleIdBase + k.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/simulator/scene.h"

namespace rackscan::sim {

// Object ids of the scripted vehicles start here; AGVs start at kAgvIdBase (box ids are 1..N below both).
inline constexpr int32_t kVehicleIdBase = 1000000;
inline constexpr int32_t kAgvIdBase = 2000000;

enum class WarehousePreset { kSmall, kMedium, kLarge };

// "small" | "medium" | "large"; INVALID_ARGUMENT otherwise.
absl::StatusOr<WarehousePreset> ParseWarehousePreset(std::string_view name);
std::string WarehousePresetName(WarehousePreset preset);

enum class VehicleKind { kForklift, kTugger, kCart };
std::string VehicleKindName(VehicleKind kind);

// Every length in metres, every probability in [0, 1].
struct WarehouseOptions {
  int rack_rows = 2;
  int bays_per_row = 4;
  int levels = 3;
  int slots_per_bay = 3;
  double bay_width_m = 2.7;
  double rack_depth_m = 1.1;
  double level_pitch_m = 1.6;     // vertical distance between beam levels
  double aisle_width_m = 3.6;     // clear width between rack rows
  double cross_aisle_m = 7.0;     // free space between the rack ends and the end walls
  double side_lane_m = 2.0;       // lane between the side wall and the low pallet row
  double low_pallet_row_m = 1.2;  // depth of the low pallet row
  double obstacle_band_m = 1.6;   // band along the far side wall with columns and clutter
  double wall_height_m = 8.0;
  double empty_slot_probability = 0.25;
  int num_vehicles = 2;           // scripted forklifts, tuggers and carts
  // The body of the vehicles that loop around the low pallet row (every third from the third on): a cart,
  // lower than the pallet stacks, or a taller truck that a 3D lidar sees over them.
  VehicleKind low_row_vehicle = VehicleKind::kCart;
  int num_clutter = 6;
  int num_columns = 2;            // static building columns in the obstacle band
};

// The options behind a preset: small = 2 rows x 4 bays x 3 levels (tests), medium = 5 x 6 x 4 (a demo,
// about 350 boxes), large = 8 x 14 x 5.
WarehouseOptions OptionsForPreset(WarehousePreset preset);

// One storage location: a bay at one level of one rack row.
struct RackLocation {
  std::string location_code;
  int aisle = 0;
  int rack = 0;
  int level = 0;
  int bin = 0;
  Cuboid volume;  // the free storage volume of the location, world frame
};

struct RackRow {
  int rack = 0;            // 1..R
  int front_aisle = 0;     // the aisle on the -y face
  int back_aisle = 0;      // the aisle on the +y face
  Cuboid footprint;        // the whole rack structure, world frame
};

struct Aisle {
  int aisle = 0;  // 1..R+1
  double center_y_m = 0.0;
  double x_min_m = 0.0;
  double x_max_m = 0.0;
  double width_m = 0.0;
};

struct BoxTruth {
  int32_t id = 0;
  Cuboid cuboid;  // world frame, z at the box centre
  std::string location_code;
  int slot = 0;   // 0-based slot within the location, along +x
};


// A scripted vehicle: follows `route` (closed, world frame) with speed
// v(t) = base_speed_mps * (1 + speed_variation * sin(2 pi t / speed_period_s + phase_rad)), starting at
// arc length start_s_m.
struct VehicleScript {
  int32_t id = 0;
  VehicleKind kind = VehicleKind::kCart;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // length, width, height of the footprint box
  std::vector<Eigen::Vector2d> route_waypoints;
  double start_s_m = 0.0;
  double base_speed_mps = 1.0;
  double speed_variation = 0.0;
  double speed_period_s = 20.0;
  double phase_rad = 0.0;
  Eigen::Vector3f color = Eigen::Vector3f(0.8f, 0.6f, 0.05f);
};

struct Warehouse {
  uint64_t seed = 0;
  WarehousePreset preset = WarehousePreset::kSmall;
  WarehouseOptions options;
  // Everything that never moves: walls, floor marks, racks, pallets, boxes, clutter, columns.
  Scene static_scene;
  std::vector<RackRow> racks;
  // The building's columns (in the obstacle band), world frame: part of the static map a layout gives.
  std::vector<Cuboid> columns;
  std::vector<Aisle> aisles;
  std::vector<RackLocation> locations;
  std::vector<BoxTruth> boxes;
  std::vector<VehicleScript> vehicles;
  // A closed aisle sweep for AGVs without navigation: down every aisle, around every rack end, back to the
  // start (driving it twice revisits every rack face).
  std::vector<Eigen::Vector2d> sweep_route;
  // The fillet radius to use for sweep_route and the vehicle routes (see RoutePath), metres.
  double route_corner_radius_m = 2.3;
};

// Generates the warehouse; INVALID_ARGUMENT for options out of range (counts < 1, non-positive lengths,
// boxes that cannot fit a level).
absl::StatusOr<Warehouse> GenerateWarehouse(uint64_t seed, const WarehouseOptions& options,
                                            WarehousePreset preset = WarehousePreset::kSmall);
absl::StatusOr<Warehouse> GenerateWarehouse(uint64_t seed, WarehousePreset preset);

// JSON helpers, all lengths in metres and angles in radians.
nlohmann::json CuboidToJson(const Cuboid& cuboid);
// The layout a WMS imports: the floor, racks, building columns, aisles and every location with its code and
// world cuboid.
nlohmann::json LayoutToJson(const Warehouse& warehouse);
// The static ground truth: every box with id, world cuboid and location code, plus the vehicle scripts.
nlohmann::json GroundTruthToJson(const Warehouse& warehouse);

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_WORLD_H_
