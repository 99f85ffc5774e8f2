#include "services/inventory_mapping/tracking/mot_format.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace rackscan::tracking {
namespace {

constexpr size_t kMinDetectionColumns = 7;  // frame,id,x,y,w,h,conf

}  // namespace

absl::StatusOr<std::map<int64_t, std::vector<Detection>>> ParseMotDetections(const std::string& text,
                                                                             const std::string& source_name) {
  std::map<int64_t, std::vector<Detection>> by_frame;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    const std::vector<absl::string_view> fields = absl::StrSplit(line, ',');
    const auto where = [&]() { return absl::StrCat(source_name, ":", line_number, ": "); };
    if (fields.size() < kMinDetectionColumns) {
      return absl::InvalidArgumentError(absl::StrCat(where(), "expected at least ", kMinDetectionColumns,
                                                     " comma-separated columns (frame,id,x,y,w,h,conf), got ",
                                                     fields.size()));
    }
    int64_t frame = 0;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(fields[0]), &frame) || frame < 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          where(), "frame must be a whole number >= 1 (MOTChallenge counts from 1), got '", fields[0], "'"));
    }
    double values[5] = {0, 0, 0, 0, 0};  // x, y, w, h, conf
    for (int i = 0; i < 5; ++i) {
      if (!absl::SimpleAtod(absl::StripAsciiWhitespace(fields[2 + i]), &values[i]) || !std::isfinite(values[i])) {
        return absl::InvalidArgumentError(
            absl::StrCat(where(), "column ", 3 + i, " must be a finite number, got '", fields[2 + i], "'"));
      }
    }
    if (values[2] <= 0.0 || values[3] <= 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "box width and height must be > 0 px, got ", values[2], " x ", values[3]));
    }
    // Corners formed in single precision from the parsed top-left corner and size.
    const float x = static_cast<float>(values[0]);
    const float y = static_cast<float>(values[1]);
    Detection detection;
    detection.x_min = x;
    detection.y_min = y;
    detection.x_max = x + static_cast<float>(values[2]);
    detection.y_max = y + static_cast<float>(values[3]);
    detection.score = static_cast<float>(values[4]);
    by_frame[frame].push_back(detection);
  }
  return by_frame;
}

absl::StatusOr<std::map<int64_t, std::vector<Detection>>> ReadMotDetections(const std::string& path) {
  std::ifstream stream(path, std::ios::binary);
  if (!stream) return absl::NotFoundError(absl::StrCat("cannot open MOTChallenge detection file ", path));
  std::ostringstream contents;
  contents << stream.rdbuf();
  return ParseMotDetections(contents.str(), path);
}

std::string FormatMotResultRow(int64_t frame, const Track& track) {
  return absl::StrFormat("%d,%d,%.3f,%.3f,%.3f,%.3f,%.6f,-1,-1,-1\n", frame, track.id, track.x_min, track.y_min,
                         track.x_max - track.x_min, track.y_max - track.y_min, track.score);
}

}  // namespace rackscan::tracking
