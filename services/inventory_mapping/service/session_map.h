#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_SESSION_MAP_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_SESSION_MAP_H_

// Reading a stored session back whole. The map objects of a stored session, for MapCreator::Restore when a session resumes after a restart: every
// counted item (with its stored points) and every uncertain area, under their stored ids. Restoring the
// uncertain areas too keeps the map creator's uncertain ids going on from the stored ones, so a new area never
// reuses, and overwrites, the row of an old one; and the areas navigation steers by survive the restart.
// Uncertain areas are stored without points: they come back as their cuboids, and the next detection merged
// into one refits it from its own points.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/map/map_creator.h"
#include "services/inventory_mapping/store/inventory_store.h"

namespace rackscan::inventory {

// The store's errors (NOT_FOUND for an unknown session, ...) pass through.
absl::StatusOr<std::vector<mapping::MapObject>> LoadSessionMap(InventoryStore& store, const std::string& session);

// Every uncertain area of the session, through as many pages as it takes. Errors as LoadSessionMap.
absl::StatusOr<std::vector<UncertainAreaRecord>> ListAllUncertainAreas(InventoryStore& store,
                                                                      const std::string& session);

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_SESSION_MAP_H_
