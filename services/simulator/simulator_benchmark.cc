// The simulator's sensor cost per frame on one core: the 640x480 camera render plus the 2 x 64 x 1024 lidar
// rays, with the AGV driving the aisle sweep in the medium warehouse. One iteration = 0.1 s simulated = one
// frame. Iterations and frames_per_second are measured in CPU time of the one thread (the figure that does not
// depend on other processes sharing the machine); the Time column is wall-clock.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "services/simulator/simulator.h"

namespace rackscan::sim {
namespace {

void RunFrames(benchmark::State& state, bool camera, bool lidar, WarehousePreset preset) {
  cv::setNumThreads(1);
  SimulatorOptions options;
  options.seed = 1;
  options.warehouse = preset;
  options.camera_rate_hz = camera ? 10.0 : 0.0;
  options.lidar_rate_hz = lidar ? 10.0 : 0.0;
  auto sim = Simulator::Create(options);
  if (!sim.ok()) {
    state.SkipWithError(std::string(sim.status().message()).c_str());
    return;
  }
  int64_t points = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    auto step = (*sim)->Step(0.1);
    if (!step.ok() || step->empty()) {
      state.SkipWithError("step failed");
      return;
    }
    points += static_cast<int64_t>(step->front().lidar.size());
    ++frames;
  }
  state.counters["points_per_frame"] = frames > 0 ? static_cast<double>(points) / frames : 0.0;
  state.counters["frames_per_second"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
}

void BM_CameraAndLidarMedium(benchmark::State& state) { RunFrames(state, true, true, WarehousePreset::kMedium); }
void BM_LidarOnlyMedium(benchmark::State& state) { RunFrames(state, false, true, WarehousePreset::kMedium); }
void BM_CameraOnlyMedium(benchmark::State& state) { RunFrames(state, true, false, WarehousePreset::kMedium); }
void BM_CameraAndLidarLarge(benchmark::State& state) { RunFrames(state, true, true, WarehousePreset::kLarge); }

BENCHMARK(BM_CameraAndLidarMedium)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LidarOnlyMedium)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CameraOnlyMedium)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CameraAndLidarLarge)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rackscan::sim
