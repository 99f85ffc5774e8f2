#include "services/vehicle_detection/scaling_series.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace rackscan::vehicle_detection {
namespace {

struct Particle {
  Eigen::Vector3d state;
  double log_likelihood;
};

}  // namespace

ScalingSeriesResult MaximizeByScalingSeries(const std::function<double(const Eigen::Vector3d&)>& log_likelihood,
                                            const Eigen::Vector3d& center, const Eigen::Vector3d& half_extent,
                                            const ScalingSeriesOptions& options, uint64_t seed, int num_stages,
                                            int particles_per_stage, int first_stage_multiplier) {
  const int stages = num_stages > 0 ? num_stages : options.num_stages;
  const int per_stage = particles_per_stage > 0 ? particles_per_stage : options.particles_per_stage;
  const int survivors = std::max(1, std::min(options.survivors, per_stage));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  ScalingSeriesResult result;
  result.best = center;
  result.best_log_likelihood = log_likelihood(center);
  result.evaluations = 1;

  std::vector<Particle> parents = {Particle{center, result.best_log_likelihood}};
  std::vector<double> parent_weights = {1.0};
  std::vector<Particle> pool;
  Eigen::Vector3d delta = half_extent;
  for (int stage = 0; stage < stages; ++stage) {
    const double progress = stages > 1 ? static_cast<double>(stage) / (stages - 1) : 1.0;
    const double temperature =
        options.initial_temperature * std::pow(options.final_temperature / options.initial_temperature, progress);
    std::discrete_distribution<int> choose(parent_weights.begin(), parent_weights.end());
    pool = parents;
    const int multiplier = first_stage_multiplier > 0 ? first_stage_multiplier : options.first_stage_multiplier;
    const int count = stage == 0 ? per_stage * std::max(1, multiplier) : per_stage;
    for (int i = 0; i < count; ++i) {
      const Particle& parent = parents[stage == 0 ? 0 : choose(rng)];
      const Eigen::Vector3d state =
          parent.state + Eigen::Vector3d(unit(rng) * delta.x(), unit(rng) * delta.y(), unit(rng) * delta.z());
      const double value = log_likelihood(state);
      ++result.evaluations;
      pool.push_back(Particle{state, value});
      if (value > result.best_log_likelihood) {
        result.best_log_likelihood = value;
        result.best = state;
      }
    }
    const int keep = std::min<int>(survivors, static_cast<int>(pool.size()));
    std::partial_sort(pool.begin(), pool.begin() + keep, pool.end(),
                      [](const Particle& a, const Particle& b) { return a.log_likelihood > b.log_likelihood; });
    parents.assign(pool.begin(), pool.begin() + keep);
    parent_weights.resize(keep);
    const double top = parents.front().log_likelihood;
    for (int k = 0; k < keep; ++k) {
      const double gap = parents[k].log_likelihood - top;
      parent_weights[k] = parents[k].log_likelihood <= -1e29 ? 0.0 : std::exp(gap / temperature);
    }
    if (parent_weights.front() <= 0.0) parent_weights.front() = 1.0;
    delta *= options.zoom;
  }
  return result;
}

}  // namespace rackscan::vehicle_detection
