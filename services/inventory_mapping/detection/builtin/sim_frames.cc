#include "services/inventory_mapping/detection/builtin/sim_frames.h"

#include <memory>
#include <random>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "services/simulator/simulator.h"

namespace rackscan::detection::builtin {

absl::StatusOr<std::vector<LabelledFrame>> RenderLabelledFrames(const SimFrameOptions& options, int count) {
  if (count < 1) return absl::InvalidArgumentError(absl::StrCat("frame count must be >= 1, got ", count));
  if (options.num_agvs < 1) return absl::InvalidArgumentError("num_agvs must be >= 1");
  if (!(options.min_interval_s > 0.0 && options.max_interval_s >= options.min_interval_s)) {
    return absl::InvalidArgumentError("need 0 < min_interval_s <= max_interval_s");
  }
  if (!(options.min_visible_fraction >= 0.0 && options.min_visible_fraction <= 1.0)) {
    return absl::InvalidArgumentError("min_visible_fraction must be in [0, 1]");
  }
  sim::SimulatorOptions sim_options;
  sim_options.seed = options.seed;
  sim_options.warehouse = options.warehouse;
  sim_options.num_agvs = options.num_agvs;
  sim_options.lidar_rate_hz = 0.0;
  sim_options.start_on_route = true;
  absl::StatusOr<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(sim_options);
  if (!simulator.ok()) return simulator.status();

  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> interval(options.min_interval_s, options.max_interval_s);
  std::vector<LabelledFrame> frames;
  frames.reserve(static_cast<size_t>(count));
  const std::vector<std::string> agv_ids = (*simulator)->agv_ids();
  while (static_cast<int>(frames.size()) < count) {
    absl::StatusOr<std::vector<sim::SensorFrame>> skipped = (*simulator)->Step(interval(random), /*capture=*/false);
    if (!skipped.ok()) return skipped.status();
    for (const std::string& agv_id : agv_ids) {
      if (static_cast<int>(frames.size()) >= count) break;
      absl::StatusOr<sim::SensorFrame> frame = (*simulator)->CaptureFrame(agv_id);
      if (!frame.ok()) return frame.status();
      if (!frame->has_image) return absl::InternalError("the simulator returned a frame without an image");
      LabelledFrame labelled;
      labelled.bgr = frame->image_bgr;
      labelled.seed = options.seed;
      labelled.stamp_s = frame->stamp_s;
      for (const sim::VisibleBox& visible : frame->truth.visible_boxes) {
        const Detection box{visible.x_min, visible.y_min, visible.x_max, visible.y_max, 1.0f, 0};
        if (visible.visible_fraction >= options.min_visible_fraction) {
          labelled.truth.push_back(box);
          labelled.truth_visible_fraction.push_back(visible.visible_fraction);
        } else {
          labelled.ignore.push_back(box);
          labelled.ignore_visible_fraction.push_back(visible.visible_fraction);
        }
      }
      frames.push_back(std::move(labelled));
    }
  }
  return frames;
}

}  // namespace rackscan::detection::builtin
