#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_PLANE_RANSAC_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_PLANE_RANSAC_H_

// The map creator's RANSAC plane fit. It returns what pcl::SACSegmentation returns for a plane (SACMODEL_PLANE,
// SAC_RANSAC, optimised coefficients, not randomly seeded, one thread) on the same input, to the last bit: the same
// samples are drawn by the same PCL code. Only the inlier count of each hypothesis and the selection of the inliers
// of the best, where RANSAC spends its time, run over a copy of the candidates in x / y / z arrays instead of
// through the index list and Eigen's dynamic-size dot product (Debian's PCL is built without SSE4.1, so its plane
// model goes point by point). plane_ransac_test
// compares both on noisy faces, on several planes, and on points within a few float steps of the threshold.
//
// An internal header of rackscan_map_creator: it exposes PCL types, and the library's public headers do not.

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <cstddef>
#include <vector>

namespace rackscan::mapping {

// Fits a plane to the points of `cloud` listed in `candidates` (indices into cloud, each valid). On return,
// `inliers` holds the indices (into cloud) within inlier_distance_m of the refined plane, and `coefficients` its
// a, b, c, d (a x + b y + c z + d = 0, unit normal). Both are empty when RANSAC finds no model (fewer than three
// candidates, or only degenerate samples). max_iterations >= 1; inlier_distance_m > 0.
void FitRansacPlane(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, const std::vector<int>& candidates,
                    double inlier_distance_m, int max_iterations, pcl::PointIndices* inliers,
                    pcl::ModelCoefficients* coefficients);

// PCL's plane model with the inlier count and selection over x / y / z arrays of its candidates; everything else, the sampling
// above all, is PCL's own. The arrays are filled once from the indices given at construction, so the model must
// not be given other indices (RANSAC does not). Public for the test, which compares the two counts.
class ContiguousPlaneModel final : public pcl::SampleConsensusModelPlane<pcl::PointXYZ> {
 public:
  ContiguousPlaneModel(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, const pcl::Indices& candidates);

  // The count of pcl::SampleConsensusModelPlane::countWithinDistance, to the last point.
  std::size_t countWithinDistance(const Eigen::VectorXf& model_coefficients, double threshold) const override;

  // The inliers of pcl::SampleConsensusModelPlane::selectWithinDistance, in its order, and its distances (behind
  // computeVariance()).
  void selectWithinDistance(const Eigen::VectorXf& model_coefficients, double threshold,
                            pcl::Indices& inliers) override;

 private:
  // The distance of candidate i from the plane, summed as PCL sums it (see countWithinDistance in the .cc).
  static float Distance(float a, float b, float c, float d, float x, float y, float z) {
    return (a * x + c * z) + (b * y + d);
  }

  std::vector<float> x_;
  std::vector<float> y_;
  std::vector<float> z_;
};

}  // namespace rackscan::mapping

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_PLANE_RANSAC_H_
