// The whole detection pipeline on synthetic merged scans of two 64 x 1024 lidars (131 072 rays), against
// PCL's EuclideanClusterExtraction on the same scans as the common baseline.
//   build/bin/vehicle_detection_benchmark
// BM_Pipeline: ground segmentation, clustering, virtual scan, differencing, fitting, velocity, tracking;
// BM_GroundAndClustering: our segmentation + clustering stages alone;
// BM_PclEuclideanClustering: PCL's Euclidean clustering (kd-tree, 0.25 m tolerance) of the same scan's
// obstacle points (after our ground segmentation, which it does not include). Each reports ms per scan;
// BM_Pipeline also reports pcl_ms (the baseline measured on the same scans in the same run) and the ratio.

#include <chrono>
#include <cmath>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include "benchmark/benchmark.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/object_clustering.h"
#include "services/vehicle_detection/synthetic_scan.h"
#include "services/vehicle_detection/vehicle_detector.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr int kScans = 30;
constexpr double kScanPeriodS = 0.1;
constexpr double kEgoSpeedMps = 1.0;
constexpr float kPclToleranceM = 0.25f;
constexpr int kPclMinClusterSize = 4;

struct Sequence {
  std::vector<PointCloud> clouds;
  std::vector<Pose2> poses;
};

// A warehouse aisle scene: racks along both sides, pallets, four forklifts driving, the AGV driving.
const Sequence& GetSequence() {
  static const Sequence* const sequence = [] {
    auto* s = new Sequence();
    testing::LidarSpec front;
    front.mount_in_vehicle_m = Eigen::Vector3d(0.8, 0.0, 2.0);
    testing::LidarSpec rear = front;
    rear.mount_in_vehicle_m = Eigen::Vector3d(-0.8, 0.0, 2.0);
    rear.max_range_m = front.max_range_m = 40.0;
    struct Mover {
      testing::SyntheticBox box;
      Eigen::Vector2d velocity;
    };
    std::vector<Mover> movers;
    for (int i = 0; i < 6; ++i) {  // Rack rows (static).
      movers.push_back({testing::SyntheticBox{Pose2{-20.0 + 8.0 * i, 6.0, 0.0}, 6.0, 1.2, 4.0, 0.0}, {0, 0}});
      movers.push_back({testing::SyntheticBox{Pose2{-20.0 + 8.0 * i, -6.0, 0.0}, 6.0, 1.2, 4.0, 0.0}, {0, 0}});
    }
    for (int i = 0; i < 4; ++i) {  // Pallets (static, low).
      movers.push_back({testing::SyntheticBox{Pose2{-6.0 + 5.0 * i, 3.5, 0.3}, 1.2, 1.0, 1.0, 0.0}, {0, 0}});
    }
    movers.push_back({testing::SyntheticBox{Pose2{10.0, -2.0, 0.0}, 3.0, 1.2, 2.1, 0.0}, {-2.0, 0.0}});
    movers.push_back({testing::SyntheticBox{Pose2{-10.0, 2.0, 0.0}, 3.0, 1.2, 2.1, 0.0}, {2.5, 0.0}});
    movers.push_back({testing::SyntheticBox{Pose2{4.0, 9.5, M_PI / 2}, 3.0, 1.2, 2.1, 0.0}, {0.0, -1.5}});
    movers.push_back({testing::SyntheticBox{Pose2{18.0, 1.5, M_PI}, 3.0, 1.2, 2.1, 0.0}, {-1.8, 0.0}});
    for (int k = 0; k < kScans; ++k) {
      const double t = k * kScanPeriodS;
      testing::SyntheticScene scene;
      for (const Mover& mover : movers) {
        testing::SyntheticBox box = mover.box;
        box.pose_map.x_m += mover.velocity.x() * t;
        box.pose_map.y_m += mover.velocity.y() * t;
        scene.boxes.push_back(box);
      }
      const Pose2 ego{kEgoSpeedMps * t, 0.0, 0.0};
      s->clouds.push_back(testing::SimulateScan(scene, ego, {front, rear}, 1000 + k));
      s->poses.push_back(ego);
    }
    return s;
  }();
  return *sequence;
}

// The obstacle points of each scan (our ground segmentation) as PCL clouds.
const std::vector<pcl::PointCloud<pcl::PointXYZ>::Ptr>& GetObstacleClouds() {
  static const auto* const clouds = [] {
    auto* result = new std::vector<pcl::PointCloud<pcl::PointXYZ>::Ptr>();
    const DetectorOptions options = WarehouseForkliftOptions();
    for (const PointCloud& cloud : GetSequence().clouds) {
      const GroundSegmentation ground = *SegmentGround(cloud, options.ground);
      pcl::PointCloud<pcl::PointXYZ>::Ptr obstacles(new pcl::PointCloud<pcl::PointXYZ>);
      for (size_t i = 0; i < cloud.points.size(); ++i) {
        if (ground.labels[i] == PointLabel::kObstacle) {
          obstacles->push_back(pcl::PointXYZ(cloud.points[i].x, cloud.points[i].y, cloud.points[i].z));
        }
      }
      result->push_back(obstacles);
    }
    return result;
  }();
  return *clouds;
}

size_t PclCluster(const pcl::PointCloud<pcl::PointXYZ>::Ptr& obstacles) {
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(obstacles);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> extraction;
  extraction.setClusterTolerance(kPclToleranceM);
  extraction.setMinClusterSize(kPclMinClusterSize);
  extraction.setSearchMethod(tree);
  extraction.setInputCloud(obstacles);
  extraction.extract(clusters);
  return clusters.size();
}

// PCL's mean time per scan over the sequence, measured once per run.
double PclMillisecondsPerScan() {
  static const double milliseconds = [] {
    const auto& clouds = GetObstacleClouds();
    const auto start = std::chrono::steady_clock::now();
    size_t clusters = 0;
    for (const auto& cloud : clouds) clusters += PclCluster(cloud);
    benchmark::DoNotOptimize(clusters);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() /
           clouds.size();
  }();
  return milliseconds;
}

void BM_Pipeline(benchmark::State& state) {
  const Sequence& sequence = GetSequence();
  auto detector = std::move(*VehicleDetector::Create(WarehouseForkliftOptions()));
  int k = 0;
  int64_t scans = 0;
  double stamp = 0.0;
  int vehicles = 0;
  double total_ms = 0.0;
  for (auto _ : state) {
    if (k == kScans) {
      state.PauseTiming();
      detector->Reset();
      k = 0;
      stamp += 10.0;
      state.ResumeTiming();
    }
    const auto start = std::chrono::steady_clock::now();
    auto result = detector->ProcessScan(sequence.clouds[k], sequence.poses[k], stamp + k * kScanPeriodS);
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      return;
    }
    vehicles += static_cast<int>(result->vehicles.size());
    ++k;
    ++scans;
  }
  state.counters["points"] = static_cast<double>(sequence.clouds[0].size());
  state.counters["vehicles_per_scan"] = static_cast<double>(vehicles) / std::max<int64_t>(1, scans);
  const double pipeline_ms = total_ms / std::max<int64_t>(1, scans);
  state.counters["pipeline_ms"] = pipeline_ms;
  state.counters["pcl_ms"] = PclMillisecondsPerScan();
  state.counters["pipeline_over_pcl"] = pipeline_ms / PclMillisecondsPerScan();
}
BENCHMARK(BM_Pipeline)->Unit(benchmark::kMillisecond)->Iterations(3 * kScans);

void BM_GroundAndClustering(benchmark::State& state) {
  const Sequence& sequence = GetSequence();
  const DetectorOptions options = WarehouseForkliftOptions();
  ObjectClusterer clusterer(options.clustering);
  int k = 0;
  for (auto _ : state) {
    const PointCloud& cloud = sequence.clouds[k++ % kScans];
    const GroundSegmentation ground = *SegmentGround(cloud, options.ground);
    auto objects = clusterer.Cluster(cloud, ground);
    benchmark::DoNotOptimize(objects.data());
  }
}
BENCHMARK(BM_GroundAndClustering)->Unit(benchmark::kMillisecond)->Iterations(3 * kScans);

void BM_PclEuclideanClustering(benchmark::State& state) {
  const auto& clouds = GetObstacleClouds();
  int k = 0;
  size_t clusters = 0;
  for (auto _ : state) clusters += PclCluster(clouds[k++ % kScans]);
  state.counters["obstacle_points"] = static_cast<double>(clouds[0]->size());
  state.counters["clusters_per_scan"] = static_cast<double>(clusters) / 3.0;
}
// PCL takes seconds per scan on these rack-heavy scans: a few iterations suffice.
BENCHMARK(BM_PclEuclideanClustering)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace rackscan::vehicle_detection
