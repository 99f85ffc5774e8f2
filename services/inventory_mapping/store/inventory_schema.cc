#include "services/inventory_mapping/store/inventory_schema.h"

namespace rackscan::inventory {
namespace {

// Times are Unix nanoseconds; lengths metres; angles radians; cuboids in the world frame (centre, full size
// length/width/height, yaw about +z). Session state: 1 open, 2 ended. Uncertainty kind: 1 detection,
// 2 position.
constexpr char kSchemaV1[] = R"sql(
CREATE TABLE rackscan_schema (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  application TEXT NOT NULL,
  version INTEGER NOT NULL
);
INSERT INTO rackscan_schema (id, application, version) VALUES (1, 'rackscan.inventory', 1);

CREATE TABLE sessions (
  session_key INTEGER PRIMARY KEY,
  warehouse TEXT NOT NULL,
  session_id TEXT NOT NULL,
  zone TEXT NOT NULL DEFAULT '',
  state INTEGER NOT NULL CHECK (state IN (1, 2)),
  start_ns INTEGER NOT NULL,
  end_ns INTEGER,
  UNIQUE (warehouse, session_id)
);
CREATE INDEX sessions_by_state ON sessions (warehouse, state);

CREATE TABLE session_vehicles (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  vehicle_id TEXT NOT NULL,
  PRIMARY KEY (session_key, vehicle_id)
) WITHOUT ROWID;

CREATE TABLE items (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  object_id INTEGER NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  length REAL NOT NULL, width REAL NOT NULL, height REAL NOT NULL, yaw REAL NOT NULL,
  confidence REAL NOT NULL,
  observations INTEGER NOT NULL,
  first_seen_ns INTEGER NOT NULL,
  last_seen_ns INTEGER NOT NULL,
  vehicle_id TEXT NOT NULL,
  location_code TEXT NOT NULL DEFAULT '',
  rack TEXT NOT NULL DEFAULT '',
  zone TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (session_key, object_id)
);
CREATE INDEX items_by_location ON items (session_key, location_code);
CREATE INDEX items_by_confidence ON items (session_key, confidence);

CREATE TABLE uncertain_areas (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  area_id INTEGER NOT NULL,
  kind INTEGER NOT NULL CHECK (kind IN (1, 2)),
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  length REAL NOT NULL, width REAL NOT NULL, height REAL NOT NULL, yaw REAL NOT NULL,
  confidence REAL NOT NULL,
  vehicle_id TEXT NOT NULL,
  last_seen_ns INTEGER NOT NULL,
  PRIMARY KEY (session_key, area_id)
);

-- Packed little-endian float32 x, y, z per point, world frame.
CREATE TABLE object_points (
  session_key INTEGER NOT NULL,
  object_id INTEGER NOT NULL,
  voxel_size_m REAL NOT NULL,
  point_count INTEGER NOT NULL,
  points BLOB NOT NULL,
  PRIMARY KEY (session_key, object_id),
  FOREIGN KEY (session_key, object_id) REFERENCES items (session_key, object_id) ON DELETE CASCADE
);

CREATE TABLE pose_samples (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  vehicle_id TEXT NOT NULL,
  stamp_ns INTEGER NOT NULL,
  x REAL NOT NULL, y REAL NOT NULL, yaw REAL NOT NULL,
  PRIMARY KEY (session_key, vehicle_id, stamp_ns)
) WITHOUT ROWID;

CREATE TABLE racks (
  warehouse TEXT NOT NULL,
  rack TEXT NOT NULL,
  zone TEXT NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  length REAL NOT NULL, width REAL NOT NULL, height REAL NOT NULL, yaw REAL NOT NULL,
  PRIMARY KEY (warehouse, rack)
) WITHOUT ROWID;

CREATE TABLE locations (
  warehouse TEXT NOT NULL,
  location_code TEXT NOT NULL,
  rack TEXT NOT NULL,
  zone TEXT NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  length REAL NOT NULL, width REAL NOT NULL, height REAL NOT NULL, yaw REAL NOT NULL,
  PRIMARY KEY (warehouse, location_code)
) WITHOUT ROWID;

CREATE TABLE expected_counts (
  warehouse TEXT NOT NULL,
  location_code TEXT NOT NULL,
  expected INTEGER NOT NULL CHECK (expected >= 0),
  PRIMARY KEY (warehouse, location_code)
) WITHOUT ROWID;
)sql";

// Counts kept exact by triggers in the same transaction as the item change, so CountItems reads a few rows
// instead of scanning items. Rows whose n dropped to 0 stay (readers skip them). The secondary indexes
// include n so the filtered count queries are answered from the index alone (SQLite's planner does not use a
// non-covering secondary index of a WITHOUT ROWID table for them).
constexpr char kSchemaV2[] = R"sql(
ALTER TABLE sessions ADD COLUMN counted_items INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN uncertain_areas INTEGER NOT NULL DEFAULT 0;

CREATE TABLE zone_counts (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  zone TEXT NOT NULL,
  n INTEGER NOT NULL,
  PRIMARY KEY (session_key, zone)
) WITHOUT ROWID;
CREATE TABLE rack_counts (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  rack TEXT NOT NULL,
  zone TEXT NOT NULL,
  n INTEGER NOT NULL,
  PRIMARY KEY (session_key, rack)
) WITHOUT ROWID;
CREATE INDEX rack_counts_by_zone ON rack_counts (session_key, zone, n);
CREATE TABLE location_counts (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  location_code TEXT NOT NULL,
  rack TEXT NOT NULL,
  zone TEXT NOT NULL,
  n INTEGER NOT NULL,
  PRIMARY KEY (session_key, location_code)
) WITHOUT ROWID;
CREATE INDEX location_counts_by_rack ON location_counts (session_key, rack, n);
CREATE INDEX location_counts_by_zone ON location_counts (session_key, zone, rack, n);
-- Covering, so min_confidence counts read only the index.
DROP INDEX items_by_confidence;
CREATE INDEX items_by_confidence_covering ON items (session_key, confidence, location_code, rack, zone);

INSERT INTO location_counts (session_key, location_code, rack, zone, n)
  SELECT session_key, location_code, MAX(rack), MAX(zone), COUNT(*) FROM items GROUP BY session_key, location_code;
INSERT INTO rack_counts (session_key, rack, zone, n)
  SELECT session_key, rack, MAX(zone), COUNT(*) FROM items GROUP BY session_key, rack;
INSERT INTO zone_counts (session_key, zone, n)
  SELECT session_key, zone, COUNT(*) FROM items GROUP BY session_key, zone;
UPDATE sessions SET
  counted_items = (SELECT COUNT(*) FROM items WHERE items.session_key = sessions.session_key),
  uncertain_areas = (SELECT COUNT(*) FROM uncertain_areas WHERE uncertain_areas.session_key = sessions.session_key);

CREATE TRIGGER items_count_insert AFTER INSERT ON items BEGIN
  INSERT INTO location_counts (session_key, location_code, rack, zone, n)
    VALUES (NEW.session_key, NEW.location_code, NEW.rack, NEW.zone, 1)
    ON CONFLICT (session_key, location_code) DO UPDATE SET n = n + 1, rack = excluded.rack, zone = excluded.zone;
  INSERT INTO rack_counts (session_key, rack, zone, n) VALUES (NEW.session_key, NEW.rack, NEW.zone, 1)
    ON CONFLICT (session_key, rack) DO UPDATE SET n = n + 1, zone = excluded.zone;
  INSERT INTO zone_counts (session_key, zone, n) VALUES (NEW.session_key, NEW.zone, 1)
    ON CONFLICT (session_key, zone) DO UPDATE SET n = n + 1;
  UPDATE sessions SET counted_items = counted_items + 1 WHERE session_key = NEW.session_key;
END;

CREATE TRIGGER items_count_delete AFTER DELETE ON items BEGIN
  UPDATE location_counts SET n = n - 1 WHERE session_key = OLD.session_key AND location_code = OLD.location_code;
  UPDATE rack_counts SET n = n - 1 WHERE session_key = OLD.session_key AND rack = OLD.rack;
  UPDATE zone_counts SET n = n - 1 WHERE session_key = OLD.session_key AND zone = OLD.zone;
  UPDATE sessions SET counted_items = counted_items - 1 WHERE session_key = OLD.session_key;
END;

CREATE TRIGGER items_count_move AFTER UPDATE OF location_code, rack, zone ON items
  WHEN OLD.location_code IS NOT NEW.location_code OR OLD.rack IS NOT NEW.rack OR OLD.zone IS NOT NEW.zone
BEGIN
  UPDATE location_counts SET n = n - 1 WHERE session_key = OLD.session_key AND location_code = OLD.location_code;
  UPDATE rack_counts SET n = n - 1 WHERE session_key = OLD.session_key AND rack = OLD.rack;
  UPDATE zone_counts SET n = n - 1 WHERE session_key = OLD.session_key AND zone = OLD.zone;
  INSERT INTO location_counts (session_key, location_code, rack, zone, n)
    VALUES (NEW.session_key, NEW.location_code, NEW.rack, NEW.zone, 1)
    ON CONFLICT (session_key, location_code) DO UPDATE SET n = n + 1, rack = excluded.rack, zone = excluded.zone;
  INSERT INTO rack_counts (session_key, rack, zone, n) VALUES (NEW.session_key, NEW.rack, NEW.zone, 1)
    ON CONFLICT (session_key, rack) DO UPDATE SET n = n + 1, zone = excluded.zone;
  INSERT INTO zone_counts (session_key, zone, n) VALUES (NEW.session_key, NEW.zone, 1)
    ON CONFLICT (session_key, zone) DO UPDATE SET n = n + 1;
END;

CREATE TRIGGER uncertain_count_insert AFTER INSERT ON uncertain_areas BEGIN
  UPDATE sessions SET uncertain_areas = uncertain_areas + 1 WHERE session_key = NEW.session_key;
END;
CREATE TRIGGER uncertain_count_delete AFTER DELETE ON uncertain_areas BEGIN
  UPDATE sessions SET uncertain_areas = uncertain_areas - 1 WHERE session_key = OLD.session_key;
END;
)sql";

// Counts by confidence band, so that CountItems with min_confidence reads a few hundred rows instead of every
// item above the threshold. An item's band is CAST(confidence * 100 AS INTEGER) (0..100; the same expression
// everywhere, so that the reader and the triggers agree on every item's band); a count with min_confidence t
// sums the bands above t's band from these tables and counts the items of t's own band from the covering
// confidence index. Kept exact by the same kind of triggers as the v2 counts, in the same transaction.
constexpr char kSchemaV3[] = R"sql(
CREATE TABLE zone_band_counts (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  zone TEXT NOT NULL,
  band INTEGER NOT NULL,
  n INTEGER NOT NULL,
  PRIMARY KEY (session_key, zone, band)
) WITHOUT ROWID;
CREATE TABLE rack_band_counts (
  session_key INTEGER NOT NULL REFERENCES sessions (session_key) ON DELETE CASCADE,
  rack TEXT NOT NULL,
  band INTEGER NOT NULL,
  zone TEXT NOT NULL,
  n INTEGER NOT NULL,
  PRIMARY KEY (session_key, rack, band)
) WITHOUT ROWID;
CREATE INDEX rack_band_counts_by_zone ON rack_band_counts (session_key, zone, rack, band, n);
-- The threshold's own band of a rack or a zone, read from the index alone.
CREATE INDEX items_by_rack_confidence ON items (session_key, rack, confidence, zone);
CREATE INDEX items_by_zone_confidence ON items (session_key, zone, confidence, rack);

INSERT INTO zone_band_counts (session_key, zone, band, n)
  SELECT session_key, zone, CAST(confidence * 100 AS INTEGER), COUNT(*) FROM items
  GROUP BY session_key, zone, CAST(confidence * 100 AS INTEGER);
INSERT INTO rack_band_counts (session_key, rack, band, zone, n)
  SELECT session_key, rack, CAST(confidence * 100 AS INTEGER), MAX(zone), COUNT(*) FROM items
  GROUP BY session_key, rack, CAST(confidence * 100 AS INTEGER);

CREATE TRIGGER items_band_insert AFTER INSERT ON items BEGIN
  INSERT INTO zone_band_counts (session_key, zone, band, n)
    VALUES (NEW.session_key, NEW.zone, CAST(NEW.confidence * 100 AS INTEGER), 1)
    ON CONFLICT (session_key, zone, band) DO UPDATE SET n = n + 1;
  INSERT INTO rack_band_counts (session_key, rack, band, zone, n)
    VALUES (NEW.session_key, NEW.rack, CAST(NEW.confidence * 100 AS INTEGER), NEW.zone, 1)
    ON CONFLICT (session_key, rack, band) DO UPDATE SET n = n + 1, zone = excluded.zone;
END;

CREATE TRIGGER items_band_delete AFTER DELETE ON items BEGIN
  UPDATE zone_band_counts SET n = n - 1
    WHERE session_key = OLD.session_key AND zone = OLD.zone AND band = CAST(OLD.confidence * 100 AS INTEGER);
  UPDATE rack_band_counts SET n = n - 1
    WHERE session_key = OLD.session_key AND rack = OLD.rack AND band = CAST(OLD.confidence * 100 AS INTEGER);
END;

CREATE TRIGGER items_band_move AFTER UPDATE OF confidence, rack, zone ON items
  WHEN CAST(OLD.confidence * 100 AS INTEGER) IS NOT CAST(NEW.confidence * 100 AS INTEGER) OR
       OLD.rack IS NOT NEW.rack OR OLD.zone IS NOT NEW.zone
BEGIN
  UPDATE zone_band_counts SET n = n - 1
    WHERE session_key = OLD.session_key AND zone = OLD.zone AND band = CAST(OLD.confidence * 100 AS INTEGER);
  UPDATE rack_band_counts SET n = n - 1
    WHERE session_key = OLD.session_key AND rack = OLD.rack AND band = CAST(OLD.confidence * 100 AS INTEGER);
  INSERT INTO zone_band_counts (session_key, zone, band, n)
    VALUES (NEW.session_key, NEW.zone, CAST(NEW.confidence * 100 AS INTEGER), 1)
    ON CONFLICT (session_key, zone, band) DO UPDATE SET n = n + 1;
  INSERT INTO rack_band_counts (session_key, rack, band, zone, n)
    VALUES (NEW.session_key, NEW.rack, CAST(NEW.confidence * 100 AS INTEGER), NEW.zone, 1)
    ON CONFLICT (session_key, rack, band) DO UPDATE SET n = n + 1, zone = excluded.zone;
END;
)sql";

// The rack band index leads with the band after the zone, so that a zone's racks at a threshold (group by rack,
// zone=C AND min_confidence=0.9) read the bands at or above it, not every band of every rack of the zone.
constexpr char kSchemaV4[] = R"sql(
DROP INDEX rack_band_counts_by_zone;
CREATE INDEX rack_band_counts_by_zone_band ON rack_band_counts (session_key, zone, band, rack, n);
)sql";

// The smallest id magnitudes a new item and a new uncertain area of the session may take: one more than any
// written to it, also of objects deleted since, so that after a restart the map creator never gives a new
// object the id of one that clients saw (MapCreator::Restore). Set from the rows left for older files.
constexpr char kSchemaV5[] = R"sql(
ALTER TABLE sessions ADD COLUMN next_item_id INTEGER NOT NULL DEFAULT 1;
ALTER TABLE sessions ADD COLUMN next_area_id INTEGER NOT NULL DEFAULT 1;
UPDATE sessions SET
  next_item_id = 1 + COALESCE((SELECT MAX(ABS(object_id)) FROM items WHERE items.session_key = sessions.session_key), 0),
  next_area_id = 1 + COALESCE((SELECT MAX(ABS(area_id)) FROM uncertain_areas
                               WHERE uncertain_areas.session_key = sessions.session_key), 0);
)sql";

}  // namespace

const std::vector<Migration>& Migrations() {
  static const std::vector<Migration>* const kMigrations = new std::vector<Migration>{
      {1, kSchemaV1},
      {2, kSchemaV2},
      {3, kSchemaV3},
      {4, kSchemaV4},
      {5, kSchemaV5},
  };
  return *kMigrations;
}

}  // namespace rackscan::inventory
