#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_STATISTICAL_OUTLIER_REMOVAL_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_STATISTICAL_OUTLIER_REMOVAL_H_

// Statistical Outlier Removal with the rule of pcl::StatisticalOutlierRemoval: for every point the mean
// distance to its k nearest neighbours; a point is an outlier when that mean exceeds the cloud's mean of it
// by more than stddev_multiplier sample standard deviations. The neighbours are found exactly through a sparse 3D grid
// whose cells adapt to the point density, which on the hundreds to thousands of points of one detection is several times
// faster than PCL's FLANN kd-tree (that one enters an OpenMP region per query);
// statistical_outlier_removal_test checks that both keep the same points.

#include <Eigen/Core>
#include <vector>

namespace rackscan::mapping {

// Indices (ascending) of the points kept. k is clamped to size - 1; clouds of fewer than 2 points are kept
// whole. Points must be finite. Deterministic.
std::vector<int> StatisticalOutlierInliers(const std::vector<Eigen::Vector3f>& points, int mean_k,
                                           double stddev_multiplier);

}  // namespace rackscan::mapping

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_MAP_STATISTICAL_OUTLIER_REMOVAL_H_
