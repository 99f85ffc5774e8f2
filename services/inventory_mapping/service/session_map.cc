#include "services/inventory_mapping/service/session_map.h"

#include "absl/time/time.h"

namespace rackscan::inventory {
namespace {

// Page size for reading a session back (the store's maximum).
constexpr int32_t kRestorePageSize = 1000;

}  // namespace

absl::StatusOr<std::vector<mapping::MapObject>> LoadSessionMap(InventoryStore& store, const std::string& session) {
  std::vector<mapping::MapObject> objects;
  std::string token;
  do {
    absl::StatusOr<Page<ItemRecord>> page = store.ListItems(session, "", kRestorePageSize, token);
    if (!page.ok()) return page.status();
    for (const ItemRecord& item : page->entries) {
      mapping::MapObject object;
      object.id = item.object_id;
      object.kind = mapping::UncertaintyKind::kCertain;
      object.confidence = item.confidence;
      object.cuboid = item.cuboid;
      object.observations = item.observations;
      object.first_stamp_ns = absl::ToUnixNanos(item.first_seen);
      object.last_stamp_ns = absl::ToUnixNanos(item.last_seen);
      object.vehicle_ids = {item.vehicle_id};
      absl::StatusOr<ObjectPoints> points = store.GetObjectPoints(session, item.object_id);
      if (points.ok()) object.points_world = points->points_m;
      objects.push_back(std::move(object));
    }
    token = page->next_page_token;
  } while (!token.empty());
  absl::StatusOr<std::vector<UncertainAreaRecord>> areas = ListAllUncertainAreas(store, session);
  if (!areas.ok()) return areas.status();
  for (const UncertainAreaRecord& area : *areas) {
    mapping::MapObject object;
    object.id = area.area_id;
    object.kind = area.kind == UncertaintyKind::kDetection ? mapping::UncertaintyKind::kDetection
                                                           : mapping::UncertaintyKind::kPosition;
    object.confidence = area.confidence;
    object.cuboid = area.cuboid;
    object.observations = 1;  // not stored
    object.first_stamp_ns = absl::ToUnixNanos(area.last_seen);
    object.last_stamp_ns = absl::ToUnixNanos(area.last_seen);
    if (!area.vehicle_id.empty()) object.vehicle_ids = {area.vehicle_id};
    objects.push_back(std::move(object));
  }
  return objects;
}

absl::StatusOr<std::vector<UncertainAreaRecord>> ListAllUncertainAreas(InventoryStore& store,
                                                                      const std::string& session) {
  std::vector<UncertainAreaRecord> areas;
  std::string token;
  do {
    absl::StatusOr<Page<UncertainAreaRecord>> page = store.ListUncertainAreas(session, kRestorePageSize, token);
    if (!page.ok()) return page.status();
    for (UncertainAreaRecord& area : page->entries) areas.push_back(std::move(area));
    token = page->next_page_token;
  } while (!token.empty());
  return areas;
}

}  // namespace rackscan::inventory
