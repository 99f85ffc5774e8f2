#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_SCHEMA_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_SCHEMA_H_

// The SQLite schema of the inventory store and its forward migrations. The table `rackscan_schema` holds one
// row (application, version); a database without it is not ours. Migration k takes version k-1 to version k
// and runs in one transaction together with the version bump, so a crash leaves either the old or the new
// version, never a half-migrated file.
//
//   v1: sessions, vehicles, items, uncertain areas, object points, pose samples, layout, expected counts.
//   v2: maintained counts (sessions.counted_items / uncertain_areas, zone_counts, rack_counts,
//       location_counts) kept exact by triggers on items and uncertain_areas, backfilled from v1 data.
//   v3: counts by confidence band per zone and per rack (zone_band_counts, rack_band_counts) for CountItems
//       with min_confidence, kept and backfilled the same way.
//   v4: the rack band index ordered (session, zone, band, rack), so a zone's racks at a threshold read only
//       the bands at or above it.

#include <vector>

namespace rackscan::inventory {

inline constexpr char kSchemaApplication[] = "rackscan.inventory";
inline constexpr int kCurrentSchemaVersion = 5;
// PRAGMA application_id ("RSCI"), so `file` and other tools can tell the database apart.
inline constexpr int kSqliteApplicationId = 0x52534349;

struct Migration {
  int to_version;
  // Statements to run; the caller bumps rackscan_schema.version in the same transaction.
  const char* sql;
};

// Migrations in order: Migrations()[k].to_version == k + 1.
const std::vector<Migration>& Migrations();

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_INVENTORY_SCHEMA_H_
