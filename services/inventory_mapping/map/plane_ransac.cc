#include "services/inventory_mapping/map/plane_ransac.h"

#include <pcl/sample_consensus/ransac.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

namespace rackscan::mapping {
namespace {

// The smallest float not below `value`: for every float f, f < value exactly when f < this. PCL compares a float
// distance with the double threshold; the count compares in float.
float SmallestFloatNotBelow(double value) {
  const float rounded = static_cast<float>(value);
  if (static_cast<double>(rounded) >= value) return rounded;
  return std::nextafter(rounded, std::numeric_limits<float>::infinity());
}

}  // namespace

ContiguousPlaneModel::ContiguousPlaneModel(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud,
                                           const pcl::Indices& candidates)
    : pcl::SampleConsensusModelPlane<pcl::PointXYZ>(cloud, candidates, /*random=*/false) {
  // From the indices the base class kept (it clears them when they outnumber the points), so that array slot
  // i is always (*indices_)[i].
  const pcl::Indices& kept = *indices_;
  x_.reserve(kept.size());
  y_.reserve(kept.size());
  z_.reserve(kept.size());
  for (const int index : kept) {
    const pcl::PointXYZ& point = (*cloud)[static_cast<size_t>(index)];
    x_.push_back(point.x);
    y_.push_back(point.y);
    z_.push_back(point.z);
  }
}

// Distance() sums in the order of the SSE dot product of Eigen that PCL's count uses on (a, b, c, d) and
// (x, y, z, 1): lanes 0 + 2 and 1 + 3 first (x86-64; another vector unit's order is checked by
// plane_ransac_test on that machine). This file is compiled with -ffp-contract=off (CMakeLists.txt), so
// a * x + c * z is never fused into one multiply-add and each step rounds as PCL's does.
std::size_t ContiguousPlaneModel::countWithinDistance(const Eigen::VectorXf& model_coefficients,
                                                      double threshold) const {
  if (!isModelValid(model_coefficients)) return 0;
  const float a = model_coefficients[0];
  const float b = model_coefficients[1];
  const float c = model_coefficients[2];
  const float d = model_coefficients[3];
  const float limit = SmallestFloatNotBelow(threshold);
  const float* x = x_.data();
  const float* y = y_.data();
  const float* z = z_.data();
  const size_t size = x_.size();
  uint32_t count = 0;  // 32-bit lanes vectorise; a crop has far fewer than 2^32 points
  for (size_t i = 0; i < size; ++i) {
    count += std::fabs(Distance(a, b, c, d, x[i], y[i], z[i])) < limit ? 1u : 0u;
  }
  return count;
}

void ContiguousPlaneModel::selectWithinDistance(const Eigen::VectorXf& model_coefficients, double threshold,
                                                pcl::Indices& inliers) {
  if (!isModelValid(model_coefficients)) return;
  const float a = model_coefficients[0];
  const float b = model_coefficients[1];
  const float c = model_coefficients[2];
  const float d = model_coefficients[3];
  const float limit = SmallestFloatNotBelow(threshold);
  const pcl::Indices& candidates = *indices_;
  const size_t size = x_.size();
  inliers.resize(size);
  error_sqr_dists_.resize(size);
  size_t kept = 0;
  for (size_t i = 0; i < size; ++i) {  // written every time, kept when within: no branch
    const float distance = std::fabs(Distance(a, b, c, d, x_[i], y_[i], z_[i]));
    inliers[kept] = candidates[i];
    error_sqr_dists_[kept] = static_cast<double>(distance);
    kept += distance < limit ? 1 : 0;
  }
  inliers.resize(kept);
  error_sqr_dists_.resize(kept);
}

void FitRansacPlane(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, const std::vector<int>& candidates,
                    double inlier_distance_m, int max_iterations, pcl::PointIndices* inliers,
                    pcl::ModelCoefficients* coefficients) {
  // The steps of pcl::SACSegmentation::segment for SAC_RANSAC with optimised coefficients.
  inliers->header = coefficients->header = cloud->header;
  inliers->indices.clear();
  coefficients->values.clear();
  const auto model = std::make_shared<ContiguousPlaneModel>(cloud, candidates);
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, inlier_distance_m);
  ransac.setMaxIterations(max_iterations);
  if (!ransac.computeModel()) return;
  ransac.getInliers(inliers->indices);
  Eigen::VectorXf sampled(model->getModelSize());
  ransac.getModelCoefficients(sampled);
  Eigen::VectorXf refined(model->getModelSize());
  model->optimizeModelCoefficients(inliers->indices, sampled, refined);
  coefficients->values.assign(refined.data(), refined.data() + refined.size());
  model->selectWithinDistance(refined, inlier_distance_m, inliers->indices);
}

}  // namespace rackscan::mapping
