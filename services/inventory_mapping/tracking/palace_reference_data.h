#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_PALACE_REFERENCE_DATA_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_PALACE_REFERENCE_DATA_H_

// Reader for the ByteTrack regression data in ../shared/data/bytetrack_palace (README there): YOLOX
// detections of the "palace" video and the reference ByteTrack output. Used by the tests and the benchmark.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/tracking/byte_tracker.h"

namespace rackscan::tracking {

struct ReferenceTrackBox {
  int64_t track_id = 0;
  // Top-left corner and size, pixels.
  float x = 0.0f;
  float y = 0.0f;
  float width = 0.0f;
  float height = 0.0f;
};

struct PalaceReferenceData {
  int frame_rate = 0;
  int track_buffer = 0;
  // Keyed by the file's frame_id (from 0), every frame in order.
  std::map<int, std::vector<Detection>> detections_by_frame;
  std::map<int, std::vector<ReferenceTrackBox>> tracks_by_frame;
};

// Reads detection_results.json and tracking_results.json from `directory`. NOT_FOUND when a file is
// missing, INVALID_ARGUMENT when one does not parse or a field is missing or not a number.
absl::StatusOr<PalaceReferenceData> ReadPalaceReferenceData(const std::string& directory);

// The data directory from $RACKSCAN_SHARED_DATA_DIR (set by ctest), or the repository's default location.
std::string PalaceReferenceDataDirectory();

}  // namespace rackscan::tracking

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_TRACKING_PALACE_REFERENCE_DATA_H_
