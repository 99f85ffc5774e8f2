// The builtin detector per 640x480 simulator frame on ONE libtorch thread (resize, forward pass, decode, NMS).

#include <cstdlib>
#include <iostream>
#include <vector>

#include <benchmark/benchmark.h>

#include "services/inventory_mapping/detection/builtin/builtin_detector.h"
#include "services/inventory_mapping/detection/builtin/sim_frames.h"

namespace rackscan::detection {
namespace {

constexpr uint64_t kBenchmarkSeed = 11;
constexpr int kBenchmarkFrames = 4;

void BM_BuiltinDetect640x480OneThread(benchmark::State& state) {
  builtin::SimFrameOptions frame_options;
  frame_options.seed = kBenchmarkSeed;
  absl::StatusOr<std::vector<builtin::LabelledFrame>> frames =
      builtin::RenderLabelledFrames(frame_options, kBenchmarkFrames);
  if (!frames.ok()) {
    state.SkipWithError(std::string(frames.status().message()).c_str());
    return;
  }
  BuiltinDetectorOptions options;
  options.num_threads = 1;
  absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(options);
  if (!detector.ok()) {
    state.SkipWithError(std::string(detector.status().message()).c_str());
    return;
  }
  size_t i = 0;
  size_t boxes = 0;
  for (auto _ : state) {
    absl::StatusOr<std::vector<Detection>> detections = (*detector)->Detect((*frames)[i++ % frames->size()].bgr);
    if (!detections.ok()) {
      state.SkipWithError(std::string(detections.status().message()).c_str());
      return;
    }
    boxes += detections->size();
    benchmark::DoNotOptimize(detections->data());
  }
  state.counters["boxes_per_frame"] = static_cast<double>(boxes) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_BuiltinDetect640x480OneThread)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace rackscan::detection
