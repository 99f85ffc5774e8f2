// Map update per frame (Algorithm 1 lines 6-20, detector and tracker excluded): ~10 tracks of ~300 lidar
// points each against a map of a few hundred boxes, in the steady state of a revisit (every track merges).
//
//   build-*/bin/map_creator_benchmark

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "benchmark/benchmark.h"
#include "services/inventory_mapping/map/map_creator.h"
#include "services/inventory_mapping/map/plane_ransac.h"
#include "services/inventory_mapping/map/statistical_outlier_removal.h"
#include "services/inventory_mapping/map/synthetic_scene.h"

namespace rackscan::mapping {
namespace {

using testing::LookingCameraPose;
using testing::MakeFrame;
using testing::ObserveBox;
using testing::SplatAsDepthPixels;
using testing::SyntheticCamera;

constexpr uint32_t kSeed = 7;
constexpr int kRows = 10;
constexpr int kColumns = 9;
constexpr int kLevels = 3;
constexpr double kRowSpacingM = 3.0;
constexpr double kColumnSpacingM = 0.55;
constexpr double kLevelSpacingM = 0.5;
constexpr double kBoxSizeM = 0.45;
constexpr double kCameraHeightM = 0.8;
constexpr double kCameraToRowM = 2.0;
constexpr int kPointsPerTrack = 300;
constexpr int kMinPointsToTrack = 150;
constexpr int kTracksPerFrame = 10;
constexpr double kNoiseM = 0.005;
constexpr int kFramesPerRow = 7;
constexpr int kTimedFrames = 16;

std::vector<Cuboid> RackScene() {
  std::vector<Cuboid> boxes;
  for (int row = 0; row < kRows; ++row) {
    for (int column = 0; column < kColumns; ++column) {
      for (int level = 0; level < kLevels; ++level) {
        Cuboid box;
        box.center_m =
            Eigen::Vector3d(3.0 + kRowSpacingM * row, -2.2 + kColumnSpacingM * column, 0.3 + kLevelSpacingM * level);
        box.size_m = Eigen::Vector3d::Constant(kBoxSizeM);
        boxes.push_back(box);
      }
    }
  }
  return boxes;
}

// The frame seen from in front of `row`, lateral offset y: the kTracksPerFrame boxes with most points.
FrameObservation FrameAt(const std::vector<Cuboid>& boxes, int row, double y_m, int64_t stamp_ns, std::mt19937* rng) {
  const SyntheticCamera camera;
  const Rigid3 pose = LookingCameraPose(
      Eigen::Vector3d(3.0 + kRowSpacingM * row - kCameraToRowM - 0.5 * kBoxSizeM, y_m, kCameraHeightM), 0.0);
  FrameObservation frame = MakeFrame("agv1", stamp_ns, pose, camera);
  for (int index = row * kColumns * kLevels; index < (row + 1) * kColumns * kLevels; ++index) {
    auto track = ObserveBox(boxes, index, pose, camera, index + 1, 0.9f, kPointsPerTrack, kNoiseM, rng);
    if (track && static_cast<int>(track->points_camera.size()) >= kMinPointsToTrack) {
      frame.tracks.push_back(std::move(*track));
    }
  }
  std::sort(frame.tracks.begin(), frame.tracks.end(), [](const TrackObservation& a, const TrackObservation& b) {
    return a.points_camera.size() > b.points_camera.size();
  });
  if (static_cast<int>(frame.tracks.size()) > kTracksPerFrame) frame.tracks.resize(kTracksPerFrame);
  return frame;
}

// Arguments: merge_opposite_faces, join_overlapping_objects and join_top_slivers (1, the defaults, or 0), so
// that each rule's cost (the opposite-face detection test and join, the overlap join of map objects, the
// top-sliver join) is measured against the same run without it, and filter_threads (2, the default, or 1).
// Wall-clock time, since the tracks are filtered on several threads.
void BM_MapUpdatePerFrame(benchmark::State& state) {
  std::mt19937 rng(kSeed);
  const std::vector<Cuboid> boxes = RackScene();
  MapCreatorOptions options;
  options.merge_opposite_faces = state.range(0) != 0;
  options.join_overlapping_objects = state.range(1) != 0;
  options.join_top_slivers = state.range(2) != 0;
  options.filter_threads = static_cast<int>(state.range(3));
  MapCreator map(options);
  int64_t stamp_ns = 0;
  // Warm-up (not timed): drive along every row so the map holds its boxes.
  for (int row = 0; row < kRows; ++row) {
    for (int step = 0; step < kFramesPerRow; ++step) {
      const double y = -2.4 + 0.8 * step;
      if (!map.Update(FrameAt(boxes, row, y, stamp_ns += 1, &rng)).ok()) {
        state.SkipWithError("warm-up update failed");
        return;
      }
    }
  }
  std::vector<FrameObservation> frames;
  for (int i = 0; i < kTimedFrames; ++i) {
    frames.push_back(FrameAt(boxes, i % kRows, -1.5 + 0.2 * (i % kFramesPerRow), 0, &rng));
  }
  int64_t tracks = 0;
  size_t next = 0;
  for (auto _ : state) {
    FrameObservation& frame = frames[next++ % frames.size()];
    frame.stamp_ns = stamp_ns += 1;
    auto update = map.Update(frame);
    benchmark::DoNotOptimize(update);
    tracks += static_cast<int64_t>(frame.tracks.size());
  }
  state.counters["tracks_per_frame"] = static_cast<double>(tracks) / static_cast<double>(state.iterations());
  state.counters["map_objects"] = static_cast<double>(map.objects().size());
  state.counters["certain"] = static_cast<double>(map.certain_count());
}
BENCHMARK(BM_MapUpdatePerFrame)
    ->ArgNames({"opposite_faces", "join_overlapping", "top_slivers", "filter_threads"})
    ->Args({1, 1, 1, 2})
    ->Args({1, 1, 1, 1})
    ->Args({1, 1, 0, 1})
    ->Args({1, 0, 0, 1})
    ->Args({0, 0, 0, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The clouds the SOR benchmarks filter: the tracks of the frame in front of row 0, either their own points
// (kPointsPerTrack each) or what the map creator gets from a depth crop of them: the points splatted as the
// default LidarDepthOptions splat returns (gain 8 px m, radius at most 6 px) and every pixel back-projected.
std::vector<std::vector<Eigen::Vector3f>> SorClouds(bool splatted) {
  constexpr double kInflationGainPxM = 8.0;
  constexpr int kMaxRadiusPx = 6;
  std::mt19937 rng(kSeed);
  const FrameObservation frame = FrameAt(RackScene(), 0, 0.0, 0, &rng);
  std::vector<std::vector<Eigen::Vector3f>> clouds;
  for (const TrackObservation& track : frame.tracks) {
    clouds.push_back(splatted
                         ? SplatAsDepthPixels(track.points_camera, SyntheticCamera(), kInflationGainPxM, kMaxRadiusPx)
                         : track.points_camera);
  }
  return clouds;
}

// The SOR step alone, one track per iteration (k = the default sor_mean_k). Argument: 1 for the splatted
// crops, 0 for the tracks' own points.
void BM_StatisticalOutlierRemovalPerTrack(benchmark::State& state) {
  const std::vector<std::vector<Eigen::Vector3f>> clouds = SorClouds(state.range(0) != 0);
  const MapCreatorOptions options;
  size_t next = 0;
  int64_t points = 0;
  for (const auto& cloud : clouds) points += static_cast<int64_t>(cloud.size());
  for (auto _ : state) {
    benchmark::DoNotOptimize(StatisticalOutlierInliers(clouds[next++ % clouds.size()], options.sor_mean_k,
                                                       options.sor_stddev_multiplier));
  }
  state.counters["points_per_track"] = static_cast<double>(points) / static_cast<double>(clouds.size());
}
BENCHMARK(BM_StatisticalOutlierRemovalPerTrack)->ArgName("splatted")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Its baseline in the same run: pcl::StatisticalOutlierRemoval (FLANN kd-tree) on the same clouds, the copy
// into a pcl::PointCloud included. Same argument.
void BM_PclStatisticalOutlierRemovalPerTrack(benchmark::State& state) {
  const std::vector<std::vector<Eigen::Vector3f>> clouds = SorClouds(state.range(0) != 0);
  const MapCreatorOptions options;
  size_t next = 0;
  pcl::Indices kept;
  for (auto _ : state) {
    const std::vector<Eigen::Vector3f>& crop = clouds[next++ % clouds.size()];
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(crop.size());
    for (const Eigen::Vector3f& p : crop) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> filter;
    filter.setInputCloud(cloud);
    filter.setMeanK(options.sor_mean_k);
    filter.setStddevMulThresh(options.sor_stddev_multiplier);
    filter.filter(kept);
    benchmark::DoNotOptimize(kept);
  }
}
BENCHMARK(BM_PclStatisticalOutlierRemovalPerTrack)->ArgName("splatted")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The first plane fit of each track (the map creator's RANSAC, default options) on the SOR benchmarks' clouds,
// converted to pcl::PointCloud before the timing. Argument: 1 for the splatted crops, 0 for the tracks' own points.
std::vector<pcl::PointCloud<pcl::PointXYZ>::ConstPtr> PlaneFitClouds(bool splatted) {
  std::vector<pcl::PointCloud<pcl::PointXYZ>::ConstPtr> clouds;
  for (const std::vector<Eigen::Vector3f>& crop : SorClouds(splatted)) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->reserve(crop.size());
    for (const Eigen::Vector3f& p : crop) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    clouds.push_back(cloud);
  }
  return clouds;
}

// Times `fit(cloud, all its indices, options, &inliers, &coefficients)` over the clouds, one per iteration.
template <typename PlaneFit>
void TimePlaneFits(benchmark::State& state, PlaneFit fit) {
  const std::vector<pcl::PointCloud<pcl::PointXYZ>::ConstPtr> clouds = PlaneFitClouds(state.range(0) != 0);
  const MapCreatorOptions options;
  size_t next = 0;
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  for (auto _ : state) {
    const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud = clouds[next++ % clouds.size()];
    std::vector<int> all(cloud->size());
    std::iota(all.begin(), all.end(), 0);
    fit(cloud, std::move(all), options, &inliers, &coefficients);
    benchmark::DoNotOptimize(inliers);
  }
}

void BM_PlaneFitPerTrack(benchmark::State& state) {
  TimePlaneFits(state, [](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, std::vector<int> all,
                          const MapCreatorOptions& options, pcl::PointIndices* inliers,
                          pcl::ModelCoefficients* coefficients) {
    FitRansacPlane(cloud, all, options.plane_inlier_distance_m, options.plane_max_iterations, inliers, coefficients);
  });
}
BENCHMARK(BM_PlaneFitPerTrack)->ArgName("splatted")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Its baseline in the same run: pcl::SACSegmentation as the map creator used it, which fits the same plane (the
// same inliers and coefficients, plane_ransac_test). Same argument.
void BM_PclPlaneFitPerTrack(benchmark::State& state) {
  TimePlaneFits(state, [](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, std::vector<int> all,
                          const MapCreatorOptions& options, pcl::PointIndices* inliers,
                          pcl::ModelCoefficients* coefficients) {
    pcl::SACSegmentation<pcl::PointXYZ> segmentation;
    segmentation.setOptimizeCoefficients(true);
    segmentation.setModelType(pcl::SACMODEL_PLANE);
    segmentation.setMethodType(pcl::SAC_RANSAC);
    segmentation.setDistanceThreshold(options.plane_inlier_distance_m);
    segmentation.setMaxIterations(options.plane_max_iterations);
    segmentation.setInputCloud(cloud);
    segmentation.setIndices(pcl::IndicesPtr(new std::vector<int>(std::move(all))));
    segmentation.segment(*inliers, *coefficients);
  });
}
BENCHMARK(BM_PclPlaneFitPerTrack)->ArgName("splatted")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rackscan::mapping
