// The tracker per frame on the palace video (314 frames, 20-48 detections each): the issue aims at
// <= 0.2 ms per frame. Each iteration runs the whole video through a fresh tracker; the counters give the
// time per frame: cpu_ms_per_frame (thread CPU time, robust to a loaded machine) and wall_ms_per_frame.

#include <chrono>
#include <ctime>
#include <memory>
#include <vector>

#include "benchmark/benchmark.h"
#include "services/inventory_mapping/tracking/byte_tracker.h"
#include "services/inventory_mapping/tracking/palace_reference_data.h"

namespace rackscan::tracking {
namespace {

double ThreadCpuSeconds() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

void RunPalace(benchmark::State& state, bool match_predicted_boxes) {
  absl::StatusOr<PalaceReferenceData> data = ReadPalaceReferenceData(PalaceReferenceDataDirectory());
  if (!data.ok()) {
    state.SkipWithError(std::string(data.status().message()).c_str());
    return;
  }
  ByteTrackerOptions options;
  options.frame_rate = data->frame_rate;
  options.track_buffer = data->track_buffer;
  options.match_predicted_boxes = match_predicted_boxes;
  const double frames = static_cast<double>(data->detections_by_frame.size());
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;
  for (auto _ : state) {
    std::unique_ptr<ByteTracker> tracker = *ByteTracker::Create(options);
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    for (const auto& [frame, detections] : data->detections_by_frame) {
      absl::StatusOr<std::vector<Track>> tracks = tracker->Update(detections);
      benchmark::DoNotOptimize(tracks);
    }
    cpu_seconds += ThreadCpuSeconds() - cpu_start;
    wall_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  const double frames_run = frames * static_cast<double>(state.iterations());
  state.counters["cpu_ms_per_frame"] = 1000.0 * cpu_seconds / frames_run;
  state.counters["wall_ms_per_frame"] = 1000.0 * wall_seconds / frames_run;
  state.counters["frames"] = frames;
}

void BM_ByteTrackerPalaceLatestUpdateBoxes(benchmark::State& state) { RunPalace(state, false); }
void BM_ByteTrackerPalacePredictedBoxes(benchmark::State& state) { RunPalace(state, true); }
BENCHMARK(BM_ByteTrackerPalaceLatestUpdateBoxes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ByteTrackerPalacePredictedBoxes)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rackscan::tracking
