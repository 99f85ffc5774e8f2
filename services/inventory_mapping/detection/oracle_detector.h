#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_ORACLE_DETECTOR_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_ORACLE_DETECTOR_H_

// The "oracle" detector, for EVALUATION ONLY, never a service default: the simulator's ground-truth boxes,
// degraded to a detector of known quality so the map creator can be studied apart from the detector. Each
// visible box is missed with miss_rate (always when less of it than min_visible_fraction is visible), its
// corners jittered by a Gaussian of jitter_px, and given a confidence drawn from a normal distribution
// clamped to [0.01, 1]; false positives (random boxes of plausible size) appear at fp_rate per frame.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {

struct OracleOptions {
  double miss_rate = 0.1;
  double false_positives_per_frame = 0.1;
  double jitter_px = 2.0;
  double confidence_mean = 0.8;
  double confidence_stddev = 0.15;
  double min_visible_fraction = 0.3;
  uint64_t seed = 1;
};

// Parses "oracle" or "oracle:miss=0.1,fp=0.1,jitter=2,conf=0.8,conf_sd=0.15,min_visible=0.3".
// INVALID_ARGUMENT naming the bad key or value.
absl::StatusOr<OracleOptions> ParseOracleSpec(const std::string& spec);

struct TruthBox {
  Detection box;  // pixels; confidence unused
  double visible_fraction = 1.0;
};

class OracleDetector {
 public:
  explicit OracleDetector(OracleOptions options);
  // Degraded detections of one frame, sorted by descending confidence; deterministic for the seed and the
  // sequence of calls.
  std::vector<Detection> Detect(const std::vector<TruthBox>& truth, int image_width, int image_height);

 private:
  OracleOptions options_;
  std::mt19937_64 random_;
};

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_ORACLE_DETECTOR_H_
