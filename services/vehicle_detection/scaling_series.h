#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_SCALING_SERIES_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_SCALING_SERIES_H_

// Scaling Series importance sampling (Petrovskaya & Khatib; Chen et al. ref. [16]) over a 3D state, e.g.
// (x, y, yaw) of a vehicle or (dx, dy, dyaw) of its motion. Stage 0 draws `first_stage_multiplier` x
// `particles_per_stage` particles uniformly from the initial box centre +- half_extent. Every later stage
// shrinks the neighbourhood by `zoom`, draws each new particle uniformly from the neighbourhood of a parent chosen among the `survivors`
// best particles so far with probability proportional to p^(1 / tau_n), where the temperature tau_n falls
// geometrically from `initial_temperature` to `final_temperature` (annealing). The best particle ever
// evaluated is returned. Deterministic for a given seed.

#include <cstdint>
#include <functional>

#include <Eigen/Core>

#include "services/vehicle_detection/options.h"

namespace rackscan::vehicle_detection {

struct ScalingSeriesResult {
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_log_likelihood = 0.0;
  int evaluations = 0;
};

// Maximizes `log_likelihood` (which may return kImpossibleLogLikelihood). `num_stages`,
// `particles_per_stage` and `first_stage_multiplier` override the options' when positive. Thread-compatible: the function is called on
// the calling thread only.
ScalingSeriesResult MaximizeByScalingSeries(const std::function<double(const Eigen::Vector3d&)>& log_likelihood,
                                            const Eigen::Vector3d& center, const Eigen::Vector3d& half_extent,
                                            const ScalingSeriesOptions& options, uint64_t seed,
                                            int num_stages = 0, int particles_per_stage = 0,
                                            int first_stage_multiplier = 0);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_SCALING_SERIES_H_
