// Per-frame cost of the yolo backend: yolo-fastest-1.1 (COCO, Darknet) on the real KITTI image 002155
// (1242 x 375), end to end through BoxDetector::Detect() (resize, forward pass, decode, NMS).
//
//   build/bin/detector_benchmark [--benchmark_filter=...]
//
// Reads the model and image from RACKSCAN_SHARED_DATA_DIR (default ../shared/data next to the source tree).
// OpenCV's thread pool is used as configured; the `threads:1` variants pin it to one thread.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {
namespace {

std::string SharedDataDir() {
  const char* dir = std::getenv("RACKSCAN_SHARED_DATA_DIR");
  return dir != nullptr ? dir : RACKSCAN_BENCHMARK_SHARED_DATA_DIR;
}

// range(0), range(1): network input width and height in pixels; range(2): OpenCV threads (0 = default).
void BM_YoloFastestKittiFrame(benchmark::State& state) {
  const std::string model_dir = SharedDataDir() + "/models/yolo-fastest-1.1-coco";
  DetectorOptions options;
  options.backend = "yolo";
  options.yolo.config_path = model_dir + "/yolo-fastest-1.1.cfg";
  options.yolo.model_path = model_dir + "/yolo-fastest-1.1.weights";
  options.yolo.input_width_px = static_cast<int>(state.range(0));
  options.yolo.input_height_px = static_cast<int>(state.range(1));
  options.yolo.class_ids_to_keep = {2, 7};
  const int previous_threads = cv::getNumThreads();
  if (state.range(2) > 0) cv::setNumThreads(static_cast<int>(state.range(2)));
  absl::StatusOr<std::unique_ptr<BoxDetector>> detector = CreateDetector(options);
  const cv::Mat image = cv::imread(SharedDataDir() + "/kitti_image/002155.png", cv::IMREAD_COLOR);
  if (!detector.ok() || image.empty()) {
    state.SkipWithError(detector.ok() ? "cannot read the KITTI image"
                                      : std::string(detector.status().message()).c_str());
    cv::setNumThreads(previous_threads);
    return;
  }
  size_t detections = 0;
  for (auto _ : state) {
    absl::StatusOr<std::vector<Detection>> result = (*detector)->Detect(image);
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      break;
    }
    detections = result->size();
    benchmark::DoNotOptimize(result);
  }
  state.counters["detections"] = static_cast<double>(detections);
  state.SetLabel((*detector)->Name());
  cv::setNumThreads(previous_threads);
}
BENCHMARK(BM_YoloFastestKittiFrame)
    ->ArgNames({"w", "h", "threads"})
    ->Args({320, 320, 0})
    ->Args({320, 320, 1})
    ->Args({960, 288, 0})
    ->Args({960, 288, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rackscan::detection
