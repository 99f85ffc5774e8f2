#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_SIM_FRAMES_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_SIM_FRAMES_H_

// Labelled camera frames from the simulator, for training and scoring the builtin detector. Each frame is a
// 640x480 BGR render of an AGV driving its sweep route plus the renderer's visible-box ground truth, split
// into positives (visible_fraction >= min_visible_fraction) and ignore regions (the rest).

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "services/inventory_mapping/detection/detector.h"
#include "services/simulator/world.h"

namespace rackscan::detection::builtin {

// A box counts as a positive (to learn and to find) when at least this fraction of it is visible; boxes seen
// less are ignore regions: neither learned as background nor counted as false positives when detected.
constexpr double kDefaultMinVisibleFraction = 0.3;

struct LabelledFrame {
  cv::Mat bgr;                      // CV_8UC3
  std::vector<Detection> truth;     // pixels; confidence 1, class 0
  std::vector<Detection> ignore;    // pixels
  std::vector<double> truth_visible_fraction;   // per truth box, the renderer's visible fraction
  std::vector<double> ignore_visible_fraction;  // per ignore box
  uint64_t seed = 0;
  double stamp_s = 0.0;
};

struct SimFrameOptions {
  uint64_t seed = 1;
  sim::WarehousePreset warehouse = sim::WarehousePreset::kMedium;
  int num_agvs = 2;  // every AGV contributes one frame per capture instant
  // Simulated seconds between capture instants, drawn uniformly from [min, max] with a generator seeded by
  // `seed` (the route is fast-forwarded without rendering in between).
  double min_interval_s = 0.6;
  double max_interval_s = 2.5;
  double min_visible_fraction = kDefaultMinVisibleFraction;
};

// Renders `count` labelled frames (count >= 1) from one simulator run. Deterministic for the options.
// INVALID_ARGUMENT for bad options; errors of the simulator pass through.
absl::StatusOr<std::vector<LabelledFrame>> RenderLabelledFrames(const SimFrameOptions& options, int count);

}  // namespace rackscan::detection::builtin

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_SIM_FRAMES_H_
