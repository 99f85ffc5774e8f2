#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_MAP_RENDERER_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_MAP_RENDERER_H_

// A top-down PNG of a session, like the inventory paper's Fig. 8: racks of the layout (grey), counted boxes
// (green), uncertain areas in detection (white) and in position (dark grey), and every vehicle's trajectory
// (red, one shade per vehicle). North (+y) is up.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/store/inventory_types.h"

namespace rackscan::inventory {

struct MapRenderInput {
  WarehouseLayout layout;
  std::vector<ItemRecord> items;
  std::vector<UncertainAreaRecord> uncertain;
  std::vector<PoseSample> poses;
};

// PNG bytes. INVALID_ARGUMENT for pixels_per_metre outside [1, 200] or a map larger than 8000 px a side (also
// when a stored pose or box lies absurdly far away).
absl::StatusOr<std::string> RenderMapPng(const MapRenderInput& input, double pixels_per_metre);

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_MAP_RENDERER_H_
