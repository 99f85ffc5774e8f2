#include "services/inventory_mapping/tracking/palace_reference_data.h"

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace rackscan::tracking {
namespace {

absl::StatusOr<nlohmann::json> ReadJson(const std::string& path) {
  std::ifstream stream(path);
  if (!stream) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  nlohmann::json json = nlohmann::json::parse(stream, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, " is not a JSON object"));
  }
  if (!json.contains("results") || !json["results"].is_array()) {
    return absl::InvalidArgumentError(absl::StrCat(path, " has no \"results\" array"));
  }
  return json;
}

// The files store numbers as strings ("387.131"); plain numbers are accepted too.
absl::StatusOr<double> NumberField(const nlohmann::json& row, const char* key, const std::string& path) {
  const auto it = row.find(key);
  if (it == row.end()) return absl::InvalidArgumentError(absl::StrCat(path, ": a row lacks \"", key, "\""));
  if (it->is_number()) return it->get<double>();
  double value = 0.0;
  if (!it->is_string() || !absl::SimpleAtod(it->get<std::string>(), &value)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\" is not a number: ", it->dump()));
  }
  return value;
}

absl::StatusOr<int> IntField(const nlohmann::json& json, const char* key, const std::string& path) {
  const auto it = json.find(key);
  if (it == json.end() || !it->is_number_integer()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\" must be an integer"));
  }
  return it->get<int>();
}

}  // namespace

absl::StatusOr<PalaceReferenceData> ReadPalaceReferenceData(const std::string& directory) {
  PalaceReferenceData data;
  const std::string detection_path = directory + "/detection_results.json";
  const std::string tracking_path = directory + "/tracking_results.json";

  absl::StatusOr<nlohmann::json> detection_json = ReadJson(detection_path);
  if (!detection_json.ok()) return detection_json.status();
  absl::StatusOr<int> fps = IntField(*detection_json, "fps", detection_path);
  absl::StatusOr<int> buffer = IntField(*detection_json, "track_buffer", detection_path);
  if (!fps.ok()) return fps.status();
  if (!buffer.ok()) return buffer.status();
  data.frame_rate = *fps;
  data.track_buffer = *buffer;
  for (const nlohmann::json& row : (*detection_json)["results"]) {
    absl::StatusOr<double> frame = NumberField(row, "frame_id", detection_path);
    absl::StatusOr<double> prob = NumberField(row, "prob", detection_path);
    absl::StatusOr<double> x = NumberField(row, "x", detection_path);
    absl::StatusOr<double> y = NumberField(row, "y", detection_path);
    absl::StatusOr<double> width = NumberField(row, "width", detection_path);
    absl::StatusOr<double> height = NumberField(row, "height", detection_path);
    for (const auto* field : {&frame, &prob, &x, &y, &width, &height}) {
      if (!field->ok()) return field->status();
    }
    // Parse as float first, as the reference did, then form the corners in float.
    const float xf = static_cast<float>(*x);
    const float yf = static_cast<float>(*y);
    Detection detection;
    detection.x_min = xf;
    detection.y_min = yf;
    detection.x_max = xf + static_cast<float>(*width);
    detection.y_max = yf + static_cast<float>(*height);
    detection.score = static_cast<float>(*prob);
    data.detections_by_frame[static_cast<int>(*frame)].push_back(detection);
  }

  absl::StatusOr<nlohmann::json> tracking_json = ReadJson(tracking_path);
  if (!tracking_json.ok()) return tracking_json.status();
  for (const nlohmann::json& row : (*tracking_json)["results"]) {
    absl::StatusOr<double> frame = NumberField(row, "frame_id", tracking_path);
    absl::StatusOr<double> id = NumberField(row, "track_id", tracking_path);
    absl::StatusOr<double> x = NumberField(row, "x", tracking_path);
    absl::StatusOr<double> y = NumberField(row, "y", tracking_path);
    absl::StatusOr<double> width = NumberField(row, "width", tracking_path);
    absl::StatusOr<double> height = NumberField(row, "height", tracking_path);
    for (const auto* field : {&frame, &id, &x, &y, &width, &height}) {
      if (!field->ok()) return field->status();
    }
    data.tracks_by_frame[static_cast<int>(*frame)].push_back(
        ReferenceTrackBox{static_cast<int64_t>(*id), static_cast<float>(*x), static_cast<float>(*y),
                          static_cast<float>(*width), static_cast<float>(*height)});
  }
  return data;
}

std::string PalaceReferenceDataDirectory() {
  const char* shared = std::getenv("RACKSCAN_SHARED_DATA_DIR");
  const std::string root = shared != nullptr ? shared : "../shared/data";
  return root + "/bytetrack_palace";
}

}  // namespace rackscan::tracking
