#include "services/inventory_mapping/map/plane_ransac.h"

#include <pcl/console/print.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::mapping {
namespace {

using CloudXYZ = pcl::PointCloud<pcl::PointXYZ>;

constexpr uint32_t kSeed = 20261224;

// What the map creator used before FitRansacPlane: pcl::SACSegmentation as the map creator configures it.
void SacSegmentationFit(const CloudXYZ::ConstPtr& cloud, const std::vector<int>& candidates, double distance_m,
                        int max_iterations, pcl::PointIndices* inliers, pcl::ModelCoefficients* coefficients) {
  pcl::SACSegmentation<pcl::PointXYZ> segmentation;
  segmentation.setOptimizeCoefficients(true);
  segmentation.setModelType(pcl::SACMODEL_PLANE);
  segmentation.setMethodType(pcl::SAC_RANSAC);
  segmentation.setDistanceThreshold(distance_m);
  segmentation.setMaxIterations(max_iterations);
  segmentation.setInputCloud(cloud);
  segmentation.setIndices(pcl::IndicesPtr(new std::vector<int>(candidates)));
  segmentation.segment(*inliers, *coefficients);
}

// A box seen at a corner: a front face (normal along camera z) and a side face at right angles, 2-4 m ahead,
// with depth noise of `noise_m` and `outliers` points anywhere around them.
CloudXYZ::Ptr CornerWithOutliers(int face_points, int side_points, int outliers, float noise_m, std::mt19937* rng) {
  std::uniform_real_distribution<float> across(-0.4f, 0.4f);
  std::uniform_real_distribution<float> depth(0.0f, 0.6f);
  std::uniform_real_distribution<float> distance(2.0f, 4.0f);
  std::normal_distribution<float> noise(0.0f, noise_m);
  std::uniform_real_distribution<float> anywhere(-1.0f, 1.0f);
  const float face_z = distance(*rng);
  CloudXYZ::Ptr cloud(new CloudXYZ);
  for (int i = 0; i < face_points; ++i) cloud->push_back(pcl::PointXYZ(across(*rng), across(*rng), face_z + noise(*rng)));
  for (int i = 0; i < side_points; ++i) {
    cloud->push_back(pcl::PointXYZ(0.4f + noise(*rng), across(*rng), face_z + depth(*rng)));
  }
  for (int i = 0; i < outliers; ++i) {
    cloud->push_back(pcl::PointXYZ(anywhere(*rng), anywhere(*rng), face_z + anywhere(*rng)));
  }
  return cloud;
}

void ExpectSameFit(const CloudXYZ::ConstPtr& cloud, const std::vector<int>& candidates, double distance_m,
                   int max_iterations) {
  pcl::PointIndices expected_inliers;
  pcl::ModelCoefficients expected_coefficients;
  SacSegmentationFit(cloud, candidates, distance_m, max_iterations, &expected_inliers, &expected_coefficients);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  FitRansacPlane(cloud, candidates, distance_m, max_iterations, &inliers, &coefficients);
  EXPECT_EQ(inliers.indices, expected_inliers.indices);
  // Bit for bit: the same samples, the same refinement.
  EXPECT_EQ(coefficients.values, expected_coefficients.values);
}

TEST(PlaneRansacTest, FitsTheSamePlaneAsSacSegmentation) {
  std::mt19937 rng(kSeed);
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE(testing::Message() << "trial " << trial);
    const int face_points = 50 + trial * 97;
    const CloudXYZ::Ptr cloud = CornerWithOutliers(face_points, face_points / (1 + trial % 3), face_points / 4,
                                                   0.004f + 0.002f * static_cast<float>(trial % 5), &rng);
    std::vector<int> all(cloud->size());
    std::iota(all.begin(), all.end(), 0);
    const double distance_m = 0.01 + 0.01 * (trial % 4);
    const int max_iterations = trial % 2 == 0 ? 100 : 1000;
    ExpectSameFit(cloud, all, distance_m, max_iterations);
  }
}

// The map creator fits later planes to the points earlier ones left, and the candidates need not be sorted.
TEST(PlaneRansacTest, FitsTheSamePlaneOnASubsetOfTheCloudInAnyOrder) {
  std::mt19937 rng(kSeed + 1);
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE(testing::Message() << "trial " << trial);
    const CloudXYZ::Ptr cloud = CornerWithOutliers(800, 600, 300, 0.006f, &rng);
    std::vector<int> subset;
    for (int i = trial % 3; i < static_cast<int>(cloud->size()); i += 1 + trial % 3) subset.push_back(i);
    if (trial % 2 == 1) std::shuffle(subset.begin(), subset.end(), rng);
    ExpectSameFit(cloud, subset, 0.02, 100);
  }
}

TEST(PlaneRansacTest, FindsNoPlaneInTooFewPointsAsSacSegmentation) {
  const pcl::console::VERBOSITY_LEVEL verbosity = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // both report the failed sampling; expected here
  CloudXYZ::Ptr cloud(new CloudXYZ);
  cloud->push_back(pcl::PointXYZ(0.0f, 0.0f, 2.0f));
  cloud->push_back(pcl::PointXYZ(0.1f, 0.0f, 2.0f));
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  FitRansacPlane(cloud, {0, 1}, 0.02, 100, &inliers, &coefficients);
  EXPECT_TRUE(inliers.indices.empty());
  EXPECT_TRUE(coefficients.values.empty());
  ExpectSameFit(cloud, {0, 1}, 0.02, 100);
  pcl::console::setVerbosityLevel(verbosity);
}

// Points whose distance from the plane lies within a few float steps of the threshold, on both sides, where a
// sum taken in another order than PCL's rounds to the other side. The count and the inliers must be PCL's
// exactly.
TEST(PlaneRansacTest, CountsAndSelectsThePointsPclDoesAtTheThreshold) {
  std::mt19937 rng(kSeed + 2);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::uniform_real_distribution<float> in_plane(-2.0f, 2.0f);
  std::uniform_int_distribution<int> steps(-6, 6);
  int differently_rounded = 0;  // points where another summation order decides otherwise
  for (int trial = 0; trial < 50; ++trial) {
    SCOPED_TRACE(testing::Message() << "trial " << trial);
    Eigen::Vector3f normal(unit(rng), unit(rng), unit(rng));
    normal.normalize();
    const Eigen::Vector3f origin(unit(rng), unit(rng), 3.0f + unit(rng));
    const Eigen::Vector3f u = normal.unitOrthogonal();
    const Eigen::Vector3f v = normal.cross(u);
    const double threshold = 0.01 + 0.005 * (trial % 7);
    Eigen::VectorXf coefficients(4);
    coefficients << normal.x(), normal.y(), normal.z(), -normal.dot(origin);
    CloudXYZ::Ptr cloud(new CloudXYZ);
    for (int i = 0; i < 4000; ++i) {
      float offset = static_cast<float>(threshold);
      for (int k = steps(rng); k != 0; k += k > 0 ? -1 : 1) {
        offset = std::nextafter(offset, k > 0 ? 1.0f : 0.0f);
      }
      const float side = i % 2 == 0 ? 1.0f : -1.0f;
      const Eigen::Vector3f p = origin + in_plane(rng) * u + in_plane(rng) * v + side * offset * normal;
      cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      const float left_to_right = ((coefficients[0] * p.x() + coefficients[1] * p.y()) + coefficients[2] * p.z()) +
                                  coefficients[3];
      const Eigen::Vector4f homogeneous(p.x(), p.y(), p.z(), 1.0f);
      if ((std::abs(left_to_right) < threshold) != (std::abs(coefficients.dot(homogeneous)) < threshold)) {
        ++differently_rounded;
      }
    }
    std::vector<int> all(cloud->size());
    std::iota(all.begin(), all.end(), 0);
    ContiguousPlaneModel model(cloud, all);
    pcl::SampleConsensusModelPlane<pcl::PointXYZ> pcl_model(cloud, all);
    EXPECT_EQ(model.countWithinDistance(coefficients, threshold),
              pcl_model.countWithinDistance(coefficients, threshold));
    pcl::Indices inliers;
    pcl::Indices pcl_inliers;
    model.selectWithinDistance(coefficients, threshold, inliers);
    pcl_model.selectWithinDistance(coefficients, threshold, pcl_inliers);
    EXPECT_EQ(inliers, pcl_inliers);
    EXPECT_EQ(model.computeVariance(), pcl_model.computeVariance());  // of the selected points' distances
  }
  // The test has teeth only if the order matters somewhere in it.
  EXPECT_GT(differently_rounded, 100);
}

}  // namespace
}  // namespace rackscan::mapping
