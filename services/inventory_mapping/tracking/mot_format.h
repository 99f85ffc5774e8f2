#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_MOT_FORMAT_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_MOT_FORMAT_H_

// MOTChallenge text files (https://motchallenge.net): one comma-separated row per box,
//   frame,id,x,y,w,h,conf,x3d,y3d,z3d
// with frames counted from 1, (x, y) the top-left corner and (w, h) the size in pixels. Detection files
// put -1 in the id column; result files the track id and -1 in the 3D columns.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/tracking/byte_tracker.h"

namespace rackscan::tracking {

// Parses detection rows (at least the 7 columns frame..conf; further columns are ignored; blank lines are
// skipped). Returns the detections keyed by frame. INVALID_ARGUMENT naming `source_name` and the line for
// a row with too few columns, a field that is not a number, a frame < 1, or a non-finite or non-positive
// width or height.
absl::StatusOr<std::map<int64_t, std::vector<Detection>>> ParseMotDetections(const std::string& text,
                                                                             const std::string& source_name);

// Reads and parses a detection file. NOT_FOUND when it cannot be opened.
absl::StatusOr<std::map<int64_t, std::vector<Detection>>> ReadMotDetections(const std::string& path);

// One result row `frame,id,x,y,w,h,conf,-1,-1,-1` with the box to 3 decimals and a trailing newline.
std::string FormatMotResultRow(int64_t frame, const Track& track);

}  // namespace rackscan::tracking

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_MOT_FORMAT_H_
