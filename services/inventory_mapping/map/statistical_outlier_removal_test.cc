#include "services/inventory_mapping/map/statistical_outlier_removal.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/inventory_mapping/map/synthetic_scene.h"

namespace rackscan::mapping {
namespace {

constexpr uint32_t kSeed = 99;

// A noisy 0.5 m square face 2 m ahead with `outliers` points scattered around it.
std::vector<Eigen::Vector3f> FaceWithOutliers(int face_points, int outliers, std::mt19937* rng) {
  std::uniform_real_distribution<float> across(-0.25f, 0.25f);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  std::uniform_real_distribution<float> anywhere(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < face_points; ++i) points.emplace_back(across(*rng), across(*rng), 2.0f + noise(*rng));
  for (int i = 0; i < outliers; ++i) points.emplace_back(anywhere(*rng), anywhere(*rng), 2.0f + anywhere(*rng));
  return points;
}

std::vector<int> PclInliers(const std::vector<Eigen::Vector3f>& points, int mean_k, double multiplier) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Eigen::Vector3f& p : points) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> filter;
  filter.setInputCloud(cloud);
  filter.setMeanK(mean_k);
  filter.setStddevMulThresh(multiplier);
  pcl::Indices kept;
  filter.filter(kept);
  std::vector<int> result(kept.begin(), kept.end());
  std::sort(result.begin(), result.end());
  return result;
}

TEST(StatisticalOutlierRemovalTest, KeepsTheSamePointsAsPcl) {
  std::mt19937 rng(kSeed);
  for (const int mean_k : {4, 12, 30}) {
    for (const double multiplier : {0.5, 1.5}) {
      const std::vector<Eigen::Vector3f> points = FaceWithOutliers(300, 15, &rng);
      EXPECT_EQ(StatisticalOutlierInliers(points, mean_k, multiplier), PclInliers(points, mean_k, multiplier))
          << "k " << mean_k << " multiplier " << multiplier;
    }
  }
}

// What a real detection crop looks like: the box face 2 m ahead, a rack beam beside it and a wall 6 m
// further back seen through the gaps, so that depth is the cloud's widest axis.
TEST(StatisticalOutlierRemovalTest, KeepsTheSamePointsAsPclWithBackgroundBehindTheFace) {
  std::mt19937 rng(kSeed);
  std::vector<Eigen::Vector3f> points = FaceWithOutliers(2000, 20, &rng);
  std::uniform_real_distribution<float> across(-0.3f, 0.3f);
  for (int i = 0; i < 300; ++i) points.emplace_back(across(rng), across(rng), 8.0f);
  for (int i = 0; i < 200; ++i) points.emplace_back(0.28f, across(rng), 2.0f + 3.0f * (across(rng) + 0.3f));
  points.emplace_back(5.0f, 5.0f, 20.0f);  // one far stray return
  for (const int mean_k : {8, 20}) {
    EXPECT_EQ(StatisticalOutlierInliers(points, mean_k, 1.5), PclInliers(points, mean_k, 1.5)) << "k " << mean_k;
  }
}

// The crops the map creator gets: every lidar return splatted over a square of pixels and each pixel
// back-projected, so the cloud is patches of points a pixel apart, nearer patches hiding farther ones. The
// k nearest neighbours of most points lie in their own patch, which is where the search skips whole cells.
TEST(StatisticalOutlierRemovalTest, KeepsTheSamePointsAsPclOnSplattedDepthPixels) {
  std::mt19937 rng(kSeed);
  std::vector<Eigen::Vector3f> returns = FaceWithOutliers(300, 15, &rng);
  std::uniform_real_distribution<float> across(-0.6f, 0.6f);
  for (int i = 0; i < 100; ++i) returns.emplace_back(across(rng), across(rng), 6.0f);
  const testing::SyntheticCamera camera;
  constexpr double kInflationGainPxM = 8.0;
  constexpr int kMaxRadiusPx = 6;
  const std::vector<Eigen::Vector3f> pixels = testing::SplatAsDepthPixels(returns, camera, kInflationGainPxM, kMaxRadiusPx);
  ASSERT_GT(pixels.size(), 10 * returns.size());
  for (const int mean_k : {8, 30}) {
    for (const double multiplier : {0.5, 1.5}) {
      EXPECT_EQ(StatisticalOutlierInliers(pixels, mean_k, multiplier), PclInliers(pixels, mean_k, multiplier))
          << "k " << mean_k << " multiplier " << multiplier;
    }
  }
}

TEST(StatisticalOutlierRemovalTest, RemovesScatteredOutliersAndKeepsTheFace) {
  std::mt19937 rng(kSeed);
  const std::vector<Eigen::Vector3f> points = FaceWithOutliers(300, 15, &rng);
  const std::vector<int> kept = StatisticalOutlierInliers(points, 12, 1.5);
  const int kept_face = std::count_if(kept.begin(), kept.end(), [](int i) { return i < 300; });
  const int kept_outliers = static_cast<int>(kept.size()) - kept_face;
  EXPECT_GE(kept_face, 290);
  EXPECT_LE(kept_outliers, 3);
}

TEST(StatisticalOutlierRemovalTest, HandlesTinyAndDuplicateClouds) {
  EXPECT_TRUE(StatisticalOutlierInliers({}, 8, 1.0).empty());
  EXPECT_THAT(StatisticalOutlierInliers({Eigen::Vector3f(1, 2, 3)}, 8, 1.0), ::testing::ElementsAre(0));
  const std::vector<Eigen::Vector3f> same(5, Eigen::Vector3f(1, 1, 1));
  EXPECT_THAT(StatisticalOutlierInliers(same, 8, 1.0), ::testing::ElementsAre(0, 1, 2, 3, 4));
}

}  // namespace
}  // namespace rackscan::mapping
