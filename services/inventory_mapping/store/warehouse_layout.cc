#include "services/inventory_mapping/store/warehouse_layout.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace rackscan::inventory {
namespace {

constexpr size_t kMaxLocationCodeLength = 64;
constexpr double kMaxAbsCoordinateM = 1.0e5;

using Json = nlohmann::json;

absl::Status CheckCuboid(const Cuboid& cuboid, absl::string_view where) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(cuboid.center_m[i]) || std::abs(cuboid.center_m[i]) > kMaxAbsCoordinateM) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": centre must be finite and within ",
                                                     kMaxAbsCoordinateM, " m of the origin"));
    }
    if (!std::isfinite(cuboid.size_m[i]) || cuboid.size_m[i] <= 0.0) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": size must be finite and positive (metres)"));
    }
  }
  if (!std::isfinite(cuboid.yaw_rad)) return absl::InvalidArgumentError(absl::StrCat(where, ": yaw must be finite"));
  return absl::OkStatus();
}

absl::StatusOr<Eigen::Vector3d> Vector3FromJson(const Json& object, const char* key, const char* alt_key,
                                                absl::string_view where) {
  const Json* value = nullptr;
  if (object.contains(key)) value = &object.at(key);
  else if (object.contains(alt_key)) value = &object.at(alt_key);
  if (value == nullptr || !value->is_array() || value->size() != 3) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": '", key, "' must be an array of 3 numbers"));
  }
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!(*value)[i].is_number()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": '", key, "' must be an array of 3 numbers"));
    }
    v[i] = (*value)[i].get<double>();
  }
  return v;
}

absl::StatusOr<Cuboid> CuboidFromJson(const Json& object, absl::string_view where) {
  if (!object.is_object()) return absl::InvalidArgumentError(absl::StrCat(where, ": the cuboid must be an object"));
  Cuboid cuboid;
  absl::StatusOr<Eigen::Vector3d> center = Vector3FromJson(object, "center", "center_m", where);
  if (!center.ok()) return center.status();
  absl::StatusOr<Eigen::Vector3d> size = Vector3FromJson(object, "size", "size_m", where);
  if (!size.ok()) return size.status();
  cuboid.center_m = *center;
  cuboid.size_m = *size;
  const char* yaw_key = object.contains("yaw") ? "yaw" : "yaw_rad";
  if (object.contains(yaw_key)) {
    if (!object.at(yaw_key).is_number()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": 'yaw' must be a number (radians)"));
    }
    cuboid.yaw_rad = object.at(yaw_key).get<double>();
  }
  absl::Status status = CheckCuboid(cuboid, where);
  if (!status.ok()) return status;
  return cuboid;
}

// A string field, or a number formatted with `number_format` (the simulator writes racks as integers).
absl::StatusOr<std::string> OptionalString(const Json& object, const char* key, absl::string_view where) {
  if (!object.contains(key) || object.at(key).is_null()) return std::string();
  const Json& value = object.at(key);
  if (value.is_string()) return value.get<std::string>();
  return absl::InvalidArgumentError(absl::StrCat(where, ": '", key, "' must be a string"));
}

// The fields of one CSV line (RFC 4180: a field may be in double quotes, "" inside one being a quote), each
// stripped of surrounding white space.
absl::StatusOr<std::vector<std::string>> SplitCsvLine(absl::string_view line, size_t expected_fields,
                                                      size_t line_number) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c != '"') {
        fields.back() += c;
      } else if (i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else {
        quoted = false;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  if (quoted) return absl::InvalidArgumentError(absl::StrFormat("line %d: a quoted field is not closed", line_number));
  if (fields.size() != expected_fields) {
    return absl::InvalidArgumentError(absl::StrFormat("line %d: expected %d comma-separated fields, got %d",
                                                      line_number, expected_fields, fields.size()));
  }
  for (std::string& field : fields) absl::StripAsciiWhitespace(&field);
  return fields;
}

// True when `line` is the header `expected` ("a,b,c"), fields quoted or not, with or without spaces.
bool IsCsvHeader(absl::string_view line, absl::string_view expected, size_t line_number) {
  const size_t expected_fields = std::count(expected.begin(), expected.end(), ',') + 1;
  absl::StatusOr<std::vector<std::string>> fields = SplitCsvLine(line, expected_fields, line_number);
  return fields.ok() && absl::StrJoin(*fields, ",") == expected;
}

std::vector<absl::string_view> CsvLines(absl::string_view text) {
  absl::ConsumePrefix(&text, "\xEF\xBB\xBF");  // The UTF-8 byte order mark that spreadsheets write.
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  for (absl::string_view& line : lines) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  }
  return lines;
}

absl::Status CheckUniqueLocations(const WarehouseLayout& layout) {
  std::set<std::string> codes;
  for (const LayoutLocation& location : layout.locations) {
    if (!codes.insert(location.location_code).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("location code '", location.location_code, "' appears more than once in the layout"));
    }
  }
  if (layout.locations.empty()) return absl::InvalidArgumentError("the layout has no locations");
  return absl::OkStatus();
}

}  // namespace

bool IsValidLocationCode(absl::string_view code) {
  if (code.empty() || code.size() > kMaxLocationCodeLength) return false;
  if (!absl::ascii_isalnum(static_cast<unsigned char>(code[0]))) return false;
  for (char c : code) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') return false;
  }
  return true;
}

std::string ZoneFromCode(absl::string_view code) {
  return std::string(code.substr(0, code.find('-')));
}

std::string RackFromCode(absl::string_view code) {
  const size_t first = code.find('-');
  if (first == absl::string_view::npos) return std::string(code);
  return std::string(code.substr(0, code.find('-', first + 1)));
}

absl::StatusOr<WarehouseLayout> ParseLayoutJson(absl::string_view json_text) {
  Json root = Json::parse(json_text.begin(), json_text.end(), nullptr, /*allow_exceptions=*/false);
  if (root.is_discarded()) return absl::InvalidArgumentError("the layout is not valid JSON");
  if (!root.is_object()) return absl::InvalidArgumentError("the layout must be a JSON object");
  WarehouseLayout layout;
  absl::StatusOr<std::string> warehouse = OptionalString(root, "warehouse", "layout");
  if (!warehouse.ok()) return warehouse.status();
  layout.warehouse = *warehouse;
  if (!root.contains("locations") || !root.at("locations").is_array()) {
    return absl::InvalidArgumentError("the layout needs a 'locations' array");
  }
  const Json& locations = root.at("locations");
  for (size_t i = 0; i < locations.size(); ++i) {
    const Json& entry = locations[i];
    std::string where = absl::StrCat("locations[", i, "]");
    if (!entry.is_object()) return absl::InvalidArgumentError(absl::StrCat(where, " must be an object"));
    const char* code_key = entry.contains("code") ? "code" : "location_code";
    if (!entry.contains(code_key) || !entry.at(code_key).is_string() ||
        !IsValidLocationCode(entry.at(code_key).get<std::string>())) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": 'code' must be a string of 1..64 characters [A-Za-z0-9_.-] starting with a letter or digit"));
    }
    LayoutLocation location;
    location.location_code = entry.at(code_key).get<std::string>();
    where = absl::StrCat(where, " ('", location.location_code, "')");
    const char* cuboid_key = entry.contains("cuboid") ? "cuboid" : "volume";
    if (!entry.contains(cuboid_key)) return absl::InvalidArgumentError(absl::StrCat(where, ": 'cuboid' is missing"));
    absl::StatusOr<Cuboid> cuboid = CuboidFromJson(entry.at(cuboid_key), where);
    if (!cuboid.ok()) return cuboid.status();
    location.cuboid = *cuboid;
    // The simulator writes "rack" as an integer; the code carries the same information.
    if (entry.contains("rack") && entry.at("rack").is_string()) location.rack = entry.at("rack").get<std::string>();
    absl::StatusOr<std::string> zone = OptionalString(entry, "zone", where);
    if (!zone.ok()) return zone.status();
    location.zone = *zone;
    if (location.rack.empty()) location.rack = RackFromCode(location.location_code);
    if (location.zone.empty()) location.zone = ZoneFromCode(location.location_code);
    layout.locations.push_back(std::move(location));
  }
  if (root.contains("racks")) {
    const Json& racks = root.at("racks");
    if (!racks.is_array()) return absl::InvalidArgumentError("'racks' must be an array");
    for (size_t i = 0; i < racks.size(); ++i) {
      const Json& entry = racks[i];
      const std::string where = absl::StrCat("racks[", i, "]");
      if (!entry.is_object()) return absl::InvalidArgumentError(absl::StrCat(where, " must be an object"));
      LayoutRack rack;
      if (entry.contains("rack") && entry.at("rack").is_string()) {
        rack.rack = entry.at("rack").get<std::string>();
      } else if (entry.contains("rack") && entry.at("rack").is_number_integer() && entry.contains("front_aisle") &&
                 entry.at("front_aisle").is_number_integer()) {
        // The simulator's numbering: codes are "A<aisle>-R<rack>-L<level>-B<bin>".
        rack.rack = absl::StrFormat("A%02d-R%02d", entry.at("front_aisle").get<int>(), entry.at("rack").get<int>());
      } else {
        return absl::InvalidArgumentError(absl::StrCat(where, ": 'rack' must be a string"));
      }
      if (!IsValidLocationCode(rack.rack)) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": rack '", rack.rack, "' is not a valid code"));
      }
      absl::StatusOr<std::string> zone = OptionalString(entry, "zone", where);
      if (!zone.ok()) return zone.status();
      rack.zone = zone->empty() ? ZoneFromCode(rack.rack) : *zone;
      const char* cuboid_key = entry.contains("cuboid") ? "cuboid" : "footprint";
      if (!entry.contains(cuboid_key)) return absl::InvalidArgumentError(absl::StrCat(where, ": 'cuboid' is missing"));
      absl::StatusOr<Cuboid> cuboid = CuboidFromJson(entry.at(cuboid_key), where);
      if (!cuboid.ok()) return cuboid.status();
      rack.footprint = *cuboid;
      layout.racks.push_back(std::move(rack));
    }
  }
  if (root.contains("floor")) {
    const Json& floor = root.at("floor");
    const auto corner = [&floor](const char* key, Eigen::Vector2d* out) {
      if (!floor.is_object() || !floor.contains(key) || !floor.at(key).is_array() || floor.at(key).size() != 2 ||
          !floor.at(key)[0].is_number() || !floor.at(key)[1].is_number()) {
        return false;
      }
      *out = Eigen::Vector2d(floor.at(key)[0].get<double>(), floor.at(key)[1].get<double>());
      return out->allFinite();
    };
    if (!corner("min_m", &layout.floor_min_m) || !corner("max_m", &layout.floor_max_m) ||
        !(layout.floor_min_m.array() < layout.floor_max_m.array()).all()) {
      return absl::InvalidArgumentError(
          "'floor' must be {\"min_m\": [x, y], \"max_m\": [x, y]} with finite numbers and min below max in x and y");
    }
    layout.has_floor = true;
  }
  if (root.contains("columns")) {
    const Json& columns = root.at("columns");
    if (!columns.is_array()) return absl::InvalidArgumentError("'columns' must be an array of cuboids");
    for (size_t i = 0; i < columns.size(); ++i) {
      absl::StatusOr<Cuboid> column = CuboidFromJson(columns[i], absl::StrCat("columns[", i, "]"));
      if (!column.ok()) return column.status();
      layout.columns.push_back(*column);
    }
  }
  absl::Status unique = CheckUniqueLocations(layout);
  if (!unique.ok()) return unique;
  return layout;
}

absl::StatusOr<WarehouseLayout> ParseLayoutCsv(absl::string_view csv_text) {
  constexpr char kHeader[] = "location_code,x,y,z,length,width,height,yaw";
  constexpr size_t kFields = 8;
  const std::vector<absl::string_view> lines = CsvLines(csv_text);
  WarehouseLayout layout;
  bool header_seen = false;
  for (size_t i = 0; i < lines.size(); ++i) {
    const absl::string_view line = absl::StripAsciiWhitespace(lines[i]);
    if (line.empty()) continue;
    if (!header_seen) {
      if (!IsCsvHeader(line, kHeader, i + 1)) {
        return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": the layout CSV must start with the header '",
                                                       kHeader, "'"));
      }
      header_seen = true;
      continue;
    }
    absl::StatusOr<std::vector<std::string>> fields = SplitCsvLine(line, kFields, i + 1);
    if (!fields.ok()) return fields.status();
    LayoutLocation location;
    location.location_code = (*fields)[0];
    if (!IsValidLocationCode(location.location_code)) {
      return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": location code '", location.location_code,
                                                     "' must be 1..64 characters [A-Za-z0-9_.-]"));
    }
    double values[kFields - 1];
    for (size_t f = 1; f < kFields; ++f) {
      if (!absl::SimpleAtod((*fields)[f], &values[f - 1])) {
        return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": field ", f + 1, " ('", (*fields)[f],
                                                       "') is not a number"));
      }
    }
    location.cuboid.center_m = Eigen::Vector3d(values[0], values[1], values[2]);
    location.cuboid.size_m = Eigen::Vector3d(values[3], values[4], values[5]);
    location.cuboid.yaw_rad = values[6];
    absl::Status status = CheckCuboid(location.cuboid, absl::StrCat("line ", i + 1));
    if (!status.ok()) return status;
    location.rack = RackFromCode(location.location_code);
    location.zone = ZoneFromCode(location.location_code);
    layout.locations.push_back(std::move(location));
  }
  if (!header_seen) return absl::InvalidArgumentError("the layout CSV is empty");
  absl::Status unique = CheckUniqueLocations(layout);
  if (!unique.ok()) return unique;
  return layout;
}

absl::StatusOr<std::unordered_map<std::string, uint64_t>> ParseExpectedCountsCsv(absl::string_view csv_text) {
  constexpr char kHeader[] = "location_code,expected_count";
  constexpr uint64_t kMaxExpectedCount = 1000000;
  const std::vector<absl::string_view> lines = CsvLines(csv_text);
  std::unordered_map<std::string, uint64_t> counts;
  bool header_seen = false;
  for (size_t i = 0; i < lines.size(); ++i) {
    const absl::string_view line = absl::StripAsciiWhitespace(lines[i]);
    if (line.empty()) continue;
    if (!header_seen) {
      if (!IsCsvHeader(line, kHeader, i + 1)) {
        return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": the expected counts CSV must start with "
                                                       "the header '", kHeader, "'"));
      }
      header_seen = true;
      continue;
    }
    absl::StatusOr<std::vector<std::string>> fields = SplitCsvLine(line, 2, i + 1);
    if (!fields.ok()) return fields.status();
    if (!IsValidLocationCode((*fields)[0])) {
      return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": location code '", (*fields)[0],
                                                     "' must be 1..64 characters [A-Za-z0-9_.-]"));
    }
    uint64_t expected = 0;
    if (!absl::SimpleAtoi((*fields)[1], &expected) || expected > kMaxExpectedCount) {
      return absl::InvalidArgumentError(absl::StrCat("line ", i + 1, ": expected_count '", (*fields)[1],
                                                     "' must be an integer in 0..", kMaxExpectedCount));
    }
    if (!counts.emplace((*fields)[0], expected).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("line ", i + 1, ": location code '", (*fields)[0], "' appears more than once"));
    }
  }
  if (!header_seen) return absl::InvalidArgumentError("the expected counts CSV is empty (it needs at least the header)");
  return counts;
}

bool CuboidContains(const Cuboid& cuboid, const Eigen::Vector3d& point) {
  const Eigen::Vector3d d = point - cuboid.center_m;
  const double c = std::cos(cuboid.yaw_rad);
  const double s = std::sin(cuboid.yaw_rad);
  const double local_x = c * d.x() + s * d.y();
  const double local_y = -s * d.x() + c * d.y();
  return std::abs(local_x) <= 0.5 * cuboid.size_m.x() && std::abs(local_y) <= 0.5 * cuboid.size_m.y() &&
         std::abs(d.z()) <= 0.5 * cuboid.size_m.z();
}

LocationIndex::LocationIndex(std::vector<LayoutLocation> locations) : locations_(std::move(locations)) {
  for (size_t i = 0; i < locations_.size(); ++i) {
    const Cuboid& cuboid = locations_[i].cuboid;
    const double c = std::abs(std::cos(cuboid.yaw_rad));
    const double s = std::abs(std::sin(cuboid.yaw_rad));
    const double half_x = 0.5 * (c * cuboid.size_m.x() + s * cuboid.size_m.y());
    const double half_y = 0.5 * (s * cuboid.size_m.x() + c * cuboid.size_m.y());
    const int64_t x0 = static_cast<int64_t>(std::floor((cuboid.center_m.x() - half_x) / kCellSizeM));
    const int64_t x1 = static_cast<int64_t>(std::floor((cuboid.center_m.x() + half_x) / kCellSizeM));
    const int64_t y0 = static_cast<int64_t>(std::floor((cuboid.center_m.y() - half_y) / kCellSizeM));
    const int64_t y1 = static_cast<int64_t>(std::floor((cuboid.center_m.y() + half_y) / kCellSizeM));
    for (int64_t ix = x0; ix <= x1; ++ix) {
      for (int64_t iy = y0; iy <= y1; ++iy) cells_[CellKey(ix, iy)].push_back(static_cast<int>(i));
    }
  }
}

const LayoutLocation* LocationIndex::Find(const Eigen::Vector3d& point) const {
  if (!point.allFinite()) return nullptr;
  const int64_t ix = static_cast<int64_t>(std::floor(point.x() / kCellSizeM));
  const int64_t iy = static_cast<int64_t>(std::floor(point.y() / kCellSizeM));
  auto it = cells_.find(CellKey(ix, iy));
  if (it == cells_.end()) return nullptr;
  const LayoutLocation* best = nullptr;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int index : it->second) {
    const LayoutLocation& location = locations_[index];
    if (!CuboidContains(location.cuboid, point)) continue;
    const double distance = (location.cuboid.center_m - point).squaredNorm();
    if (best == nullptr || distance < best_distance ||
        (distance == best_distance && location.location_code < best->location_code)) {
      best = &location;
      best_distance = distance;
    }
  }
  return best;
}

}  // namespace rackscan::inventory
