// Per-cycle costs of the navigation controller's obstacle handling on one real simulated scan (the 3D small
// warehouse, the two-lidar rig, 2 x 64 x 1024 rays): thinning (all the latest-scan mode does), the obstacle
// memory's update on top of it, and the safety check along the arcs of a straight and a turning action, and of
// all 15 actions (every EXPLORE cycle).

#include <algorithm>

#include <benchmark/benchmark.h>

#include "services/navigation/obstacle_memory.h"
#include "services/navigation/safety_monitor.h"
#include "services/simulator/simulator.h"

namespace rackscan::navigation {
namespace {

// The first lidar frame of agv-1 on seed 1, from its start pose on the sweep route.
const sim::SensorFrame& Frame() {
  static const sim::SensorFrame frame = [] {
    sim::SimulatorOptions options;
    options.seed = 1;
    options.camera_rate_hz = 0.0;
    auto simulator = sim::Simulator::Create(options);
    if (!simulator.ok()) std::abort();
    auto captured = (*simulator)->CaptureFrame("agv-1");
    if (!captured.ok()) std::abort();
    return *captured;
  }();
  return frame;
}

void BM_ThinObstaclePoints(benchmark::State& state) {
  const sim::SensorFrame& frame = Frame();
  size_t thinned = 0;
  for (auto _ : state) {
    const std::vector<Eigen::Vector3f> points = ThinObstaclePoints(frame.lidar, ObstacleMemoryOptions());
    thinned = points.size();
    benchmark::DoNotOptimize(points.data());
  }
  state.counters["cloud_points"] = static_cast<double>(frame.lidar.size());
  state.counters["thinned_points"] = static_cast<double>(thinned);
}
BENCHMARK(BM_ThinObstaclePoints)->Unit(benchmark::kMillisecond);

// Integrate + PointsInVehicleFrame, alternating between two poses 5 cm apart (the memory is full after the
// first iteration, as in steady driving).
void BM_ObstacleMemoryUpdate(benchmark::State& state) {
  const sim::SensorFrame& frame = Frame();
  const std::vector<Eigen::Vector3f> points = ThinObstaclePoints(frame.lidar, ObstacleMemoryOptions());
  ObstacleMemory memory{ObstacleMemoryOptions()};
  const Pose2 poses[2] = {frame.localization_pose,
                          Pose2{frame.localization_pose.x_m + 0.05, frame.localization_pose.y_m,
                                frame.localization_pose.yaw_rad}};
  int i = 0;
  for (auto _ : state) {
    memory.Integrate(poses[i % 2], points);
    const std::vector<Eigen::Vector3f> remembered = memory.PointsInVehicleFrame(poses[i % 2]);
    benchmark::DoNotOptimize(remembered.data());
    ++i;
  }
  state.counters["cells"] = static_cast<double>(memory.cells());
}
BENCHMARK(BM_ObstacleMemoryUpdate)->Unit(benchmark::kMillisecond);

// state.range(0): the action (0 straight slow, 6 right large, 14 straight fast).
void BM_SafetyCheck(benchmark::State& state) {
  const sim::SensorFrame& frame = Frame();
  const std::vector<Eigen::Vector3f> points = ThinObstaclePoints(frame.lidar, ObstacleMemoryOptions());
  const SafetyMonitor safety(SafetyOptions(), *kinematics::BicycleModel::Create(kinematics::BicycleModelParams()));
  const int action = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const SafetyDecision decision = safety.Check(action, frame.localization_pose, points, {});
    benchmark::DoNotOptimize(decision.action);
  }
}
BENCHMARK(BM_SafetyCheck)->Arg(0)->Arg(6)->Arg(14)->Unit(benchmark::kMicrosecond);

// All 15 actions: what the controller checks every EXPLORE cycle so the policy chooses among the allowed ones.
void BM_SafetyAllowedActions(benchmark::State& state) {
  const sim::SensorFrame& frame = Frame();
  const std::vector<Eigen::Vector3f> points = ThinObstaclePoints(frame.lidar, ObstacleMemoryOptions());
  const SafetyMonitor safety(SafetyOptions(), *kinematics::BicycleModel::Create(kinematics::BicycleModelParams()));
  int allowed = 0;
  for (auto _ : state) {
    const auto mask = safety.AllowedActions(frame.localization_pose, points, {});
    allowed = static_cast<int>(std::count(mask.begin(), mask.end(), true));
    benchmark::DoNotOptimize(mask.data());
  }
  state.counters["allowed_actions"] = allowed;
}
BENCHMARK(BM_SafetyAllowedActions)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rackscan::navigation
