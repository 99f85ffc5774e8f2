// Depth image from a 130k-point lidar cloud (the issue aims at <= 3 ms), 640 x 480 camera.
//  - BM_DepthImage360Scan: a 64-ring x 2048-column (131,072 points) 360 degree scan of a warehouse-like
//    room (walls 4-15 m away, seeded jitter): about a quarter of the returns fall in the camera's view,
//    the rest are rejected by the depth / image tests, as on the vehicle.
//  - BM_DepthImageAllInView: the same number of returns, all inside the view at 1-20 m, the worst case
//    for splatting.

#include <cmath>
#include <memory>
#include <random>

#include "benchmark/benchmark.h"
#include "services/inventory_mapping/depth/lidar_depth_projector.h"

namespace rackscan::depth {
namespace {

constexpr uint32_t kSeed = 42;
constexpr int kRings = 64;
constexpr int kColumns = 2048;

Rigid3 CameraFromVehicle() {
  Rigid3 vehicle_from_camera = Rigid3::Identity();
  Eigen::Matrix3d body_from_optical;
  body_from_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  vehicle_from_camera.linear() = body_from_optical;
  vehicle_from_camera.translation() = Eigen::Vector3d(0.3, 0.0, 1.2);
  return vehicle_from_camera.inverse();
}

PointCloud ScanOfRoom() {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> wall_distance(4.0, 15.0);
  std::normal_distribution<double> noise(0.0, 0.02);
  PointCloud cloud;
  cloud.frame = "base_link";
  cloud.points.reserve(kRings * kColumns);
  std::vector<double> column_range(kColumns);
  // Piecewise-constant obstacles: racks at various distances every 32 columns.
  for (int c = 0; c < kColumns; c += 32) {
    const double range = wall_distance(rng);
    for (int k = c; k < c + 32; ++k) column_range[k] = range;
  }
  for (int ring = 0; ring < kRings; ++ring) {
    const double elevation = (-22.5 + 45.0 * ring / (kRings - 1)) * M_PI / 180.0;
    for (int c = 0; c < kColumns; ++c) {
      const double azimuth = 2.0 * M_PI * c / kColumns;
      const double range = column_range[c] + noise(rng);
      cloud.points.push_back(CloudPoint{static_cast<float>(range * std::cos(elevation) * std::cos(azimuth)),
                                        static_cast<float>(range * std::cos(elevation) * std::sin(azimuth)),
                                        static_cast<float>(1.2 + range * std::sin(elevation)), 1.0f});
    }
  }
  return cloud;
}

PointCloud AllInView() {
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> depth(1.0, 20.0);
  std::uniform_real_distribution<double> tan_x(-1.0, 1.0);    // 90 degree horizontal field of view
  std::uniform_real_distribution<double> tan_y(-0.75, 0.75);  // 480 / 640 of it vertically
  PointCloud cloud;
  cloud.frame = "base_link";
  for (int i = 0; i < kRings * kColumns; ++i) {
    const double z = depth(rng);
    // Vehicle frame: x forward (camera z), y left (-camera x), z up (-camera y), camera 0.3 m ahead, 1.2 m up.
    cloud.points.push_back(CloudPoint{static_cast<float>(0.3 + z), static_cast<float>(-tan_x(rng) * z),
                                      static_cast<float>(1.2 - tan_y(rng) * z), 1.0f});
  }
  return cloud;
}

void Run(benchmark::State& state, const PointCloud& cloud) {
  absl::StatusOr<std::unique_ptr<LidarDepthProjector>> projector =
      LidarDepthProjector::Create(PinholeIntrinsics(), CameraFromVehicle(), LidarDepthOptions());
  if (!projector.ok()) {
    state.SkipWithError(std::string(projector.status().message()).c_str());
    return;
  }
  int64_t used = 0;
  for (auto _ : state) {
    absl::StatusOr<DepthImage> image = (*projector)->Project(cloud);
    used = image->points_used;
    benchmark::DoNotOptimize(image);
  }
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["points_used"] = static_cast<double>(used);
}

void BM_DepthImage360Scan(benchmark::State& state) { Run(state, ScanOfRoom()); }
void BM_DepthImageAllInView(benchmark::State& state) { Run(state, AllInView()); }
BENCHMARK(BM_DepthImage360Scan)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthImageAllInView)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rackscan::depth
