#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_WAREHOUSE_LAYOUT_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_WAREHOUSE_LAYOUT_H_

// Warehouse layout files and the point-in-location lookup.
//
// Accepted layout files (world frame, metres, radians; yaw about +z; cuboid z is the centre height):
//  1. JSON, the documented shape:
//       {"warehouse": "w1", "locations": [{"code": "A-01-2-3", "rack": "A-01", "zone": "A",
//         "cuboid": {"center": [x, y, z], "size": [l, w, h], "yaw": rad}}],
//        "racks": [{"rack": "A-01", "zone": "A", "cuboid": {...}}]}        ("racks" optional)
//     "warehouse", "rack" and "zone" are optional; a missing rack/zone is derived from the code.
//  2. JSON, the simulator's layout (services/simulator/world.cc LayoutToJson, "format":
//     "rackscan.warehouse_layout.v1"): locations[] with "location_code" and "volume" {"center_m", "size_m",
//     "yaw_rad"}, racks[] with "rack", "front_aisle" and "footprint", and "floor" {"min_m": [x, y], "max_m":
//     [x, y]}, the floor rectangle (optional in either shape). Keys "center_m"/"size_m"/"yaw_rad" are
//     accepted in the documented shape too, and "location_code" for "code".
//  3. CSV with the header `location_code,x,y,z,length,width,height,yaw`; rack and zone are derived.
// Derivation from a code split at '-': zone = the first part, rack = the first two parts ("A-01-2-3" -> zone
// "A", rack "A-01"; "A02-R02-L3-B05" -> zone "A02", rack "A02-R02"). A code with one part is its own rack
// and zone.

#include <string>
#include "absl/strings/string_view.h"
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/store/inventory_types.h"

namespace rackscan::inventory {

// Parses a JSON layout (either shape above). INVALID_ARGUMENT naming the entry and field for malformed
// input: bad JSON, missing fields, non-finite or non-positive sizes, duplicate or badly formed codes.
absl::StatusOr<WarehouseLayout> ParseLayoutJson(absl::string_view json_text);
// Parses the CSV layout; INVALID_ARGUMENT naming the line for malformed input.
absl::StatusOr<WarehouseLayout> ParseLayoutCsv(absl::string_view csv_text);

// Expected counts from a WMS: CSV with the header `location_code,expected_count`, counts >= 0, codes unique.
absl::StatusOr<std::unordered_map<std::string, uint64_t>> ParseExpectedCountsCsv(absl::string_view csv_text);

// A location code: 1..64 characters of [A-Za-z0-9_.-], starting with a letter or digit.
bool IsValidLocationCode(absl::string_view code);
// zone and rack from a code as described above.
std::string ZoneFromCode(absl::string_view code);
std::string RackFromCode(absl::string_view code);

// True when `point` (world frame) lies inside the oriented cuboid (boundary included).
bool CuboidContains(const Cuboid& cuboid, const Eigen::Vector3d& point);

// Finds the location whose cuboid contains a point. Immutable after construction, so safe to share between
// threads. Uses a uniform grid over the floor plane, so a lookup costs a few cuboid tests.
class LocationIndex {
 public:
  explicit LocationIndex(std::vector<LayoutLocation> locations);

  // The containing location, or nullptr when the point is outside every location. When locations overlap,
  // the one whose centre is nearest the point wins (ties by code).
  const LayoutLocation* Find(const Eigen::Vector3d& point) const;
  size_t size() const { return locations_.size(); }

 private:
  static constexpr double kCellSizeM = 2.0;
  int64_t CellKey(int64_t ix, int64_t iy) const { return ix * 1000003 + iy; }

  std::vector<LayoutLocation> locations_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_WAREHOUSE_LAYOUT_H_
