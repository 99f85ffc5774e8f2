#include "services/vehicle_detection/ground_segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace rackscan::vehicle_detection {
namespace {

struct Prototype {
  double range_m;
  double z_m;
};

// Least-squares line z = a + b r through the prototypes, slope clamped to +-max_slope, evaluated at r.
double PredictGround(const std::vector<Prototype>& window, double range_m, double max_slope) {
  const Prototype& last = window.back();
  if (window.size() < 2) return last.z_m;
  double sr = 0, sz = 0, srr = 0, srz = 0;
  for (const Prototype& p : window) {
    sr += p.range_m;
    sz += p.z_m;
    srr += p.range_m * p.range_m;
    srz += p.range_m * p.z_m;
  }
  const double n = static_cast<double>(window.size());
  const double denominator = n * srr - sr * sr;
  double slope = 0.0;
  constexpr double kMinRangeSpreadM2 = 1e-6;
  if (std::abs(denominator) > kMinRangeSpreadM2) slope = (n * srz - sr * sz) / denominator;
  slope = std::clamp(slope, -max_slope, max_slope);
  // Anchor the line at the newest prototype so a slope change is followed without lag.
  return last.z_m + slope * (range_m - last.range_m);
}

}  // namespace

float FastAtan2(float y, float x) {
  const float ax = std::abs(x);
  const float ay = std::abs(y);
  const float largest = std::max(ax, ay);
  if (largest == 0.0f) return 0.0f;
  const float a = std::min(ax, ay) / largest;
  const float s = a * a;
  // atan(a) on [0, 1], Abramowitz & Stegun style minimax polynomial, |error| < 1e-5.
  float r = a * (0.9998660f + s * (-0.3302995f + s * (0.1801410f + s * (-0.0851330f + s * 0.0208351f))));
  constexpr float kHalfPi = 1.57079632679f;
  constexpr float kPi = 3.14159265359f;
  if (ay > ax) r = kHalfPi - r;
  if (x < 0.0f) r = kPi - r;
  return y < 0.0f ? -r : r;
}

absl::StatusOr<GroundSegmentation> SegmentGround(const PointCloud& cloud, const GroundSegmentationOptions& options) {
  GroundSegmentation result;
  const absl::Status status = SegmentGround(cloud, options, &result);
  if (!status.ok()) return status;
  return result;
}

absl::Status SegmentGround(const PointCloud& cloud, const GroundSegmentationOptions& options,
                           GroundSegmentation* result) {
  const int num_sectors = options.num_sectors;
  const int num_cells = static_cast<int>(std::ceil(options.max_range_m / options.cell_length_m));
  const double sector_per_rad = num_sectors / (2.0 * M_PI);
  const double cells_per_m = 1.0 / options.cell_length_m;
  const size_t n = cloud.points.size();

  result->labels.assign(n, PointLabel::kIgnored);
  result->range_m.resize(n);      // every entry is written below
  result->azimuth_rad.resize(n);  // every entry is written below
  result->height_above_ground_m.assign(n, 0.0f);
  result->cell_of_point.assign(n, -1);
  result->num_ground = 0;
  result->num_obstacle = 0;
  // Holds each cell's lowest point first; the walk below replaces it by the cell's ground height.
  std::vector<float>& ground_z = result->ground_z_m;
  ground_z.assign(static_cast<size_t>(num_sectors) * num_cells, std::numeric_limits<float>::infinity());

  for (size_t i = 0; i < n; ++i) {
    const CloudPoint& p = cloud.points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      return absl::InvalidArgumentError(absl::StrCat("point ", i, " has a non-finite coordinate"));
    }
    const float range = std::sqrt(p.x * p.x + p.y * p.y);
    const float azimuth = FastAtan2(p.y, p.x);
    result->range_m[i] = range;
    result->azimuth_rad[i] = azimuth;
    if (range >= options.max_range_m) continue;
    const int sector = std::min(num_sectors - 1, static_cast<int>((azimuth + M_PI) * sector_per_rad));
    const int cell = std::min(num_cells - 1, static_cast<int>(range * cells_per_m));
    const int32_t index = sector * num_cells + cell;
    result->cell_of_point[i] = index;
    ground_z[index] = std::min(ground_z[index], p.z);
  }

  // Ground height per cell, sector by sector, outwards.
  std::vector<Prototype> window;
  window.reserve(options.fit_window_cells + 1);
  for (int sector = 0; sector < num_sectors; ++sector) {
    window.clear();
    window.push_back(Prototype{0.0, options.ground_z_at_origin_m});
    bool found_ground = false;
    for (int cell = 0; cell < num_cells; ++cell) {
      const int index = sector * num_cells + cell;
      const double cell_range = (cell + 0.5) * options.cell_length_m;
      const double predicted = PredictGround(window, cell_range, options.max_slope);
      const float z = ground_z[index];  // the cell's lowest point
      ground_z[index] = static_cast<float>(predicted);
      if (!std::isfinite(z)) continue;
      bool accept = false;
      if (!found_ground) {
        accept = std::abs(z - options.ground_z_at_origin_m) <= options.initial_ground_tolerance_m;
      } else {
        const Prototype& last = window.back();
        const double run = std::max(cell_range - last.range_m, options.cell_length_m);
        const double slope = (z - last.z_m) / run;
        // The step allowance grows by one cell of the steepest slope, so a ramp starting is followed.
        accept = std::abs(slope) <= options.max_slope &&
                 z - predicted <= options.max_step_m + options.max_slope * options.cell_length_m;
        // A prototype far below the line is a dip in the floor (or a reflection): follow it if the slope allows.
      }
      if (!accept) continue;
      found_ground = true;
      ground_z[index] = z;
      if (static_cast<int>(window.size()) >= options.fit_window_cells) window.erase(window.begin());
      window.push_back(Prototype{cell_range, z});
    }
  }

  for (size_t i = 0; i < n; ++i) {
    const int32_t index = result->cell_of_point[i];
    if (index < 0) continue;
    const float height = cloud.points[i].z - ground_z[index];
    result->height_above_ground_m[i] = height;
    if (height <= options.ground_height_threshold_m) {
      result->labels[i] = PointLabel::kGround;
      ++result->num_ground;
    } else if (height <= options.max_obstacle_height_m) {
      result->labels[i] = PointLabel::kObstacle;
      ++result->num_obstacle;
    }
  }
  return absl::OkStatus();
}

}  // namespace rackscan::vehicle_detection
