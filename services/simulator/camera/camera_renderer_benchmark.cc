// Camera renderer speed on synthetic warehouses, 640x480, one core: 3 parallel aisles of 12-bay, 5-level racks
// full of boxes (7713 cuboids, about 2500 drawn after culling), and a single 8-bay, 4-level aisle (about a
// thousand cuboids, the size the simulator budget was written for).

#include <string>

#include <benchmark/benchmark.h>

#include "services/simulator/camera/aisle_test_scene.h"
#include "services/simulator/camera/camera_renderer.h"

namespace rackscan::sim {
namespace {

constexpr double kHorizontalFovDeg = 90.0;

Scene BenchmarkWarehouse() {
  AisleSceneOptions options;
  options.aisles = 3;
  options.bays_per_rack = 12;
  options.levels = 5;
  options.forklift = true;
  options.seed = 7;
  return MakeAisleScene(options);
}

Scene SingleAisle() {
  AisleSceneOptions options;
  options.aisles = 1;
  options.bays_per_rack = 8;
  options.levels = 4;
  options.forklift = true;
  options.seed = 7;
  return MakeAisleScene(options);
}

void RenderAisle(benchmark::State& state, bool motion_blur, double yaw_rad, bool single_aisle = false) {
  const Scene scene = single_aisle ? SingleAisle() : BenchmarkWarehouse();
  // In the middle aisle (y = aisle pitch) of the warehouse or in the single aisle, near its start, 1.3 m up.
  const double aisle_y = single_aisle ? 0.0 : 3.2 + 2 * 1.1 + 0.2;
  const PinholeCamera camera = PinholeCamera::FromHorizontalFov(
      640, 480, kHorizontalFovDeg, CameraPoseLookingAlong(1.0, aisle_y, 1.3, yaw_rad));
  RenderOptions options;
  options.motion_blur = motion_blur;
  const CameraRenderer renderer(options);
  uint64_t frame = 0;
  size_t visible_boxes = 0;
  for (auto _ : state) {
    auto image = renderer.Render(scene, camera, frame++);
    if (!image.ok()) {
      state.SkipWithError(std::string(image.status().message()).c_str());
      return;
    }
    visible_boxes = image->boxes.size();
    benchmark::DoNotOptimize(image->bgr.data);
  }
  state.counters["primitives"] = static_cast<double>(scene.primitives.size());
  state.counters["visible_boxes"] = static_cast<double>(visible_boxes);
}

void BM_RenderAisleLookingAlong(benchmark::State& state) { RenderAisle(state, false, 0.0); }
void BM_RenderAisleLookingAtRack(benchmark::State& state) { RenderAisle(state, false, 1.2); }
void BM_RenderAisleWithMotionBlur(benchmark::State& state) { RenderAisle(state, true, 0.0); }
void BM_RenderSingleAisleLookingAlong(benchmark::State& state) { RenderAisle(state, false, 0.0, true); }

BENCHMARK(BM_RenderAisleLookingAlong)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderAisleLookingAtRack)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderAisleWithMotionBlur)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderSingleAisleLookingAlong)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rackscan::sim
