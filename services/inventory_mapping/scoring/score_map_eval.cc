// `rackscan-eval score-map`: scores an exported inventory (the CSV of `rackscan-wms export`) against the
// simulator's ground truth (the JSON of `rackscan-sim --truth_out`), by the rule of map_scoring.h.
//
//   rackscan-eval score-map --counts counts.csv --truth truth.json [--json]
//
// Rows of kind "item" are the counted boxes; "uncertain_detection" / "uncertain_position" rows are the
// uncertain areas. recall is over every ground-truth box of the warehouse (a short run that never saw part of
// it scores low; `rackscan-eval inventory` scores recall over the boxes the route saw).
// per_rack lists, for each rack of either side, the boxes counted on it (the CSV's rack column, from the
// layout), its ground-truth boxes (the rack of a truth box is its location code up to the rack,
// "A01-R01-L2-B03" -> "A01-R01", the store's naming of simulator layouts) and how many of those were matched.

#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "services/inventory_mapping/scoring/map_scoring.h"
#include "tests/eval/eval_json.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::scoring {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitError = 1;

int Fail(const std::string& message) {
  std::cerr << "rackscan-eval score-map: " << message << "\n";
  return kExitError;
}

struct Inventory {
  std::vector<Cuboid> counted;
  std::vector<std::string> counted_rack;  // per counted box; "" outside every rack or without the column
  std::vector<Cuboid> uncertain;
};

struct Truth {
  std::vector<Cuboid> boxes;
  std::vector<std::string> rack;  // per box
};

// "A01-R01-L2-B03" -> "A01-R01"; a code without two dashes is its own rack.
std::string RackOfLocationCode(const std::string& code) {
  const size_t first = code.find('-');
  if (first == std::string::npos) return code;
  const size_t second = code.find('-', first + 1);
  return second == std::string::npos ? code : code.substr(0, second);
}

absl::StatusOr<Inventory> ReadCountsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read --counts ", path));
  std::string line;
  if (!std::getline(in, line)) return absl::InvalidArgumentError(absl::StrCat(path, " is empty"));
  std::map<std::string, size_t> column;
  const std::vector<std::string> header = absl::StrSplit(line, ',');
  for (size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  for (const char* name : {"kind", "x", "y", "z", "length", "width", "height", "yaw", "confidence"}) {
    if (!column.count(name)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, " has no column '", name, "': is it a CSV from `rackscan-wms export --format csv`?"));
    }
  }
  Inventory inventory;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string> fields = absl::StrSplit(line, ',');
    if (fields.size() != header.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", line_number, ": ", fields.size(), " fields, the header has ", header.size()));
    }
    double values[8];
    const char* names[8] = {"x", "y", "z", "length", "width", "height", "yaw", "confidence"};
    for (int i = 0; i < 8; ++i) {
      if (!absl::SimpleAtod(fields[column[names[i]]], &values[i])) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", line_number, ": '", fields[column[names[i]]], "' is not a number (", names[i], ")"));
      }
    }
    // The confidence column is checked to be a number; the matching does not use it.
    Cuboid object;
    object.center_m = Eigen::Vector3d(values[0], values[1], values[2]);
    object.size_m = Eigen::Vector3d(values[3], values[4], values[5]);
    object.yaw_rad = values[6];
    const std::string& kind = fields[column["kind"]];
    if (kind == "item") {
      inventory.counted.push_back(object);
      inventory.counted_rack.push_back(column.count("rack") ? fields[column["rack"]] : "");
    } else if (kind.rfind("uncertain", 0) == 0) {
      inventory.uncertain.push_back(object);
    } else {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": unknown kind '", kind, "'"));
    }
  }
  return inventory;
}

absl::StatusOr<Truth> ReadTruthJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read --truth ", path));
  const nlohmann::json json = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.contains("boxes") || !json["boxes"].is_array()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, " is not a ground-truth file with a 'boxes' array (from `rackscan-sim --truth_out`)"));
  }
  Truth truth;
  for (const nlohmann::json& box : json["boxes"]) {
    const nlohmann::json& cuboid = box.value("cuboid", nlohmann::json());
    if (!cuboid.is_object() || !cuboid.contains("center_m") || !cuboid.contains("size_m") ||
        cuboid["center_m"].size() != 3 || cuboid["size_m"].size() != 3) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": box ", truth.boxes.size(), " has no cuboid with center_m and size_m"));
    }
    Cuboid c;
    for (int i = 0; i < 3; ++i) {
      c.center_m[i] = cuboid["center_m"][i].get<double>();
      c.size_m[i] = cuboid["size_m"][i].get<double>();
    }
    c.yaw_rad = cuboid.value("yaw_rad", 0.0);
    truth.boxes.push_back(c);
    const nlohmann::json code = box.value("location_code", nlohmann::json());
    truth.rack.push_back(code.is_string() ? RackOfLocationCode(code.get<std::string>()) : "");
  }
  return truth;
}

int RunScoreMap(const eval::EvalArgs& args) {
  const std::string counts_path = args.GetString("counts", "");
  const std::string truth_path = args.GetString("truth", "");
  const bool json = args.GetBool("json");
  if (absl::Status status = args.Finish(); !status.ok()) return Fail(std::string(status.message()));
  if (counts_path.empty() || truth_path.empty()) return Fail("give --counts counts.csv and --truth truth.json");
  absl::StatusOr<Inventory> inventory = ReadCountsCsv(counts_path);
  if (!inventory.ok()) return Fail(std::string(inventory.status().message()));
  absl::StatusOr<Truth> truth = ReadTruthJson(truth_path);
  if (!truth.ok()) return Fail(std::string(truth.status().message()));
  const MapScore score = ScoreMap(inventory->counted, inventory->uncertain, truth->boxes);
  struct RackTally {
    int64_t counted = 0;
    int64_t truth = 0;
    int64_t matched = 0;
  };
  std::map<std::string, RackTally> racks;
  for (const std::string& rack : inventory->counted_rack) ++racks[rack].counted;
  for (size_t i = 0; i < truth->boxes.size(); ++i) {
    RackTally& tally = racks[truth->rack[i]];
    ++tally.truth;
    if (score.matched[i]) ++tally.matched;
  }
  nlohmann::json per_rack = nlohmann::json::array();
  for (const auto& [rack, tally] : racks) {
    per_rack.push_back({{"rack", rack}, {"counted", tally.counted}, {"truth", tally.truth},
                        {"matched", tally.matched}});
  }
  const size_t truth_boxes = truth->boxes.size();
  const nlohmann::json result = {
      {"counted", score.counted},
      {"ground_truth_boxes", truth_boxes},
      {"true_positives", score.true_positives},
      {"false_positives", score.false_positives},
      {"double_counts", score.double_counts},
      {"precision", eval::OrNull(score.Precision())},
      {"recall", eval::Ratio(score.true_positives, truth_boxes)},
      {"uncertain_areas", inventory->uncertain.size()},
      {"uncertain_true", score.uncertain_true},
      {"uncertain_false", score.uncertain_false},
      {"mean_position_error_m", eval::OrNull(score.MeanPositionErrorM())},
      {"per_rack", per_rack},
  };
  std::cout << (json ? result.dump() : result.dump(2)) << "\n";
  return kExitOk;
}

RACKSCAN_EVAL_SUBCOMMAND("score-map", "an exported inventory CSV scored against the simulator's ground-truth JSON",
                         RunScoreMap);

}  // namespace
}  // namespace rackscan::scoring
