#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_TYPES_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_TYPES_H_

// Plain records the InventoryStore reads and writes. They mirror the messages of
// proto/rackscan/v1/inventory_mapping.proto (the gRPC adapter converts), without depending on protobuf.
// Geometry is in the world (warehouse map) frame, metres and radians; times are absl::Time (stored as Unix
// nanoseconds).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/time/time.h"
#include "common/geometry.h"

namespace rackscan::inventory {

enum class SessionState { kOpen = 1, kEnded = 2 };
enum class UncertaintyKind { kDetection = 1, kPosition = 2 };
enum class GroupBy { kUnspecified = 0, kNone = 1, kZone = 2, kRack = 3, kLocation = 4 };
enum class ExportFormat { kCsv = 1, kJson = 2 };

struct SessionRecord {
  // warehouses/{warehouse}/sessions/{session}
  std::string name;
  std::string warehouse;
  std::string session_id;
  // "" when the session counts the whole warehouse.
  std::string zone;
  SessionState state = SessionState::kOpen;
  absl::Time start_time;
  // Set once the session has ended.
  std::optional<absl::Time> end_time;
  uint64_t counted_items = 0;
  uint64_t uncertain_areas = 0;
  std::vector<std::string> vehicle_ids;
  // One more than the largest id magnitude of any item, and of any uncertain area, ever written to the session
  // (deleted ones included): the smallest a new one may take, so that no id names two objects.
  int64_t next_item_id = 1;
  int64_t next_area_id = 1;
};

// A counted object of the map (a certain map object; the map creator's positive ids).
struct ItemRecord {
  // The map creator's object id, unique within a session.
  int64_t object_id = 0;
  Cuboid cuboid;
  double confidence = 0.0;  // [0, 1]
  uint32_t observations = 0;
  absl::Time first_seen;
  absl::Time last_seen;
  std::string vehicle_id;
  // Filled by the store from the warehouse layout when written (the location whose cuboid contains the
  // centre); "" when the centre is outside every location. Ignored on write.
  std::string location_code;
  std::string rack;
  std::string zone;
  // Output only: warehouses/{w}/sessions/{s}/items/{object_id}.
  std::string name;
};

// An area the map is not sure about: a detection below Td or a position the plane fit could not confirm.
struct UncertainAreaRecord {
  // The map creator's id for the uncertain object (it uses negative ids), unique within a session.
  int64_t area_id = 0;
  Cuboid cuboid;
  UncertaintyKind kind = UncertaintyKind::kDetection;
  double confidence = 0.0;
  std::string vehicle_id;
  absl::Time last_seen;
  // Output only: warehouses/{w}/sessions/{s}/uncertainAreas/{area_id}.
  std::string name;
};

// The voxelized points of one counted object, world frame, metres (stored as packed float32 x, y, z).
struct ObjectPoints {
  int64_t object_id = 0;
  double voxel_size_m = 0.0;
  std::vector<Eigen::Vector3f> points_m;
};

// One pose sample of a vehicle's trajectory in the world frame.
struct PoseSample {
  std::string vehicle_id;
  absl::Time stamp;
  Pose2 pose;
};

// Everything one frame (or a few frames) of the map creator changed; written in one transaction.
struct FrameBatch {
  // Inserted, or replaced when the object id exists (the location code is re-assigned from the layout).
  std::vector<ItemRecord> upsert_items;
  // Objects merged away or discarded; unknown ids are ignored.
  std::vector<int64_t> delete_item_ids;
  std::vector<UncertainAreaRecord> upsert_uncertain_areas;
  // Uncertain areas that became certain, were merged or discarded; unknown ids are ignored.
  std::vector<int64_t> delete_uncertain_area_ids;
  // Replaces the stored points of each object; the object must be in the session (or in this batch).
  std::vector<ObjectPoints> object_points;
  std::vector<PoseSample> poses;
};

// One storage location of the warehouse layout.
struct LayoutLocation {
  std::string location_code;
  std::string rack;
  std::string zone;
  Cuboid cuboid;  // the storage volume, world frame
};

struct LayoutRack {
  std::string rack;
  std::string zone;
  Cuboid footprint;  // world frame
};

struct WarehouseLayout {
  std::string warehouse;
  std::vector<LayoutRack> racks;
  std::vector<LayoutLocation> locations;
  // The floor rectangle, world frame, metres, when the layout gives one (the simulator's does): outside it
  // are the walls. has_floor false: not given.
  bool has_floor = false;
  Eigen::Vector2d floor_min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d floor_max_m = Eigen::Vector2d::Zero();
  // The building's columns, world frame, when the layout lists them (the simulator's does; not stored).
  std::vector<Cuboid> columns;
};

struct ItemCount {
  // The group's key: "" for GroupBy::kNone, else the zone, rack or location code ("" for items outside
  // every known location).
  std::string key;
  uint64_t count = 0;
};

struct CountResult {
  std::vector<ItemCount> counts;  // ordered by key
  uint64_t total = 0;
};

struct Discrepancy {
  std::string location_code;
  uint64_t expected = 0;
  uint64_t counted = 0;
};

template <typename T>
struct Page {
  std::vector<T> entries;
  // "" on the last page.
  std::string next_page_token;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_TYPES_H_
