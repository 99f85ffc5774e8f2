#include "services/vehicle_detection/likelihood_field_model.h"

#include <array>
#include <cmath>

namespace rackscan::vehicle_detection {
namespace {

// erf(x) for |x| >= kErfTableLimit is +-1 to within 1.6e-8.
constexpr double kErfTableLimit = 4.0;
constexpr int kErfTableSize = 8193;
// Points farther than this many sigmas outside the outer ring have no mass on any region.
constexpr double kCullSigmas = 4.0;

struct ErfTable {
  std::array<float, kErfTableSize> values;
  double scale;  // Table steps per unit of x.
  ErfTable() {
    scale = (kErfTableSize - 1) / (2.0 * kErfTableLimit);
    for (int i = 0; i < kErfTableSize; ++i) values[i] = static_cast<float>(std::erf(-kErfTableLimit + i / scale));
  }
};

const ErfTable& Table() {
  static const ErfTable* const table = new ErfTable();
  return *table;
}

// The Gaussian's cumulative mass below `bound` along one axis: 0.5 (1 + erf((bound - q) / (sqrt2 sigma))).
inline double Cumulative(const ErfTable& table, double bound, double q, double inv_sqrt2_sigma) {
  const double x = (bound - q) * inv_sqrt2_sigma;
  if (x <= -kErfTableLimit) return 0.0;
  if (x >= kErfTableLimit) return 1.0;
  const double position = (x + kErfTableLimit) * table.scale;
  const int index = static_cast<int>(position);
  const double fraction = position - index;
  const double erf = table.values[index] + fraction * (table.values[index + 1] - table.values[index]);
  return 0.5 * (1.0 + erf);
}

struct Geometry {
  double xi, xs, xo;  // Half extents: inside, surface outer edge, outside ring outer edge (length axis).
  double yi, ys, yo;  // Same along the width axis.
};

Geometry MakeGeometry(const MeasurementModelOptions& o) {
  const double half_delta = 0.5 * o.surface_thickness_m;
  Geometry g;
  g.xi = 0.5 * o.length_m - half_delta;
  g.xs = 0.5 * o.length_m + half_delta;
  g.xo = g.xs + o.outside_margin_m;
  g.yi = 0.5 * o.width_m - half_delta;
  g.ys = 0.5 * o.width_m + half_delta;
  g.yo = g.ys + o.outside_margin_m;
  return g;
}

// The four integrals of a point already in the vehicle frame, flipped so the visible edges are at +x / +y.
// R1 spans y in [-ys, ys] when the length surface is not visible and [-ys, yi] when it is (the shared corner
// square belongs to R0).
inline void PointIntegrals(const ErfTable& table, const Geometry& g, double qx, double qy, double inv_sqrt2_sigma,
                           bool length_visible, double* i0, double* i1, double* i2, double* i3) {
  const double fx_mo = Cumulative(table, -g.xo, qx, inv_sqrt2_sigma);
  const double fx_ms = Cumulative(table, -g.xs, qx, inv_sqrt2_sigma);
  const double fx_mi = Cumulative(table, -g.xi, qx, inv_sqrt2_sigma);
  const double fx_pi = Cumulative(table, g.xi, qx, inv_sqrt2_sigma);
  const double fx_ps = Cumulative(table, g.xs, qx, inv_sqrt2_sigma);
  const double fx_po = Cumulative(table, g.xo, qx, inv_sqrt2_sigma);
  const double fy_mo = Cumulative(table, -g.yo, qy, inv_sqrt2_sigma);
  const double fy_ms = Cumulative(table, -g.ys, qy, inv_sqrt2_sigma);
  const double fy_mi = Cumulative(table, -g.yi, qy, inv_sqrt2_sigma);
  const double fy_pi = Cumulative(table, g.yi, qy, inv_sqrt2_sigma);
  const double fy_ps = Cumulative(table, g.ys, qy, inv_sqrt2_sigma);
  const double fy_po = Cumulative(table, g.yo, qy, inv_sqrt2_sigma);
  const double mx_inside = fx_pi - fx_mi;
  const double mx_surface = fx_ps - fx_ms;
  const double mx_outer = fx_po - fx_mo;
  const double mx_edge = fx_ps - fx_pi;
  const double my_inside = fy_pi - fy_mi;
  const double my_surface = fy_ps - fy_ms;
  const double my_outer = fy_po - fy_mo;
  const double my_edge = fy_ps - fy_pi;
  *i0 = mx_surface * my_edge;
  *i1 = mx_edge * (length_visible ? fy_pi - fy_ms : my_surface);
  *i2 = mx_inside * my_inside;
  *i3 = mx_outer * my_outer - mx_surface * my_surface;
}

// Visibility of the edges in the vehicle frame: +1 when the +x (+y) edge faces the viewpoint, -1 for the
// -x (-y) edge, 0 when neither does.
inline int EdgeSide(double viewpoint_coordinate, double half_extent) {
  if (viewpoint_coordinate > half_extent) return 1;
  if (viewpoint_coordinate < -half_extent) return -1;
  return 0;
}

}  // namespace

double FastErf(double x) {
  if (x <= -kErfTableLimit) return -1.0;
  if (x >= kErfTableLimit) return 1.0;
  return 2.0 * Cumulative(Table(), x, 0.0, 1.0) - 1.0;
}

double RectangleIntegralByQuarterPlanes(const Eigen::Vector2d& point, double x_min, double x_max, double y_min,
                                        double y_max, double sigma_m) {
  const double k = 1.0 / (std::sqrt(2.0) * sigma_m);
  auto quarter = [&](double xp, double yp) {
    return 0.25 * (1.0 + std::erf((point.x() - xp) * k)) * (1.0 + std::erf((point.y() - yp) * k));
  };
  const double i_d = quarter(x_min, y_min);
  const double i_b = quarter(x_max, y_max);
  const double i_a = quarter(x_max, y_min);
  const double i_c = quarter(x_min, y_max);
  return i_d + i_b - i_a - i_c;
}

LikelihoodFieldModel::LikelihoodFieldModel(const MeasurementModelOptions& options)
    : VehicleMeasurementModel(options) {
  Table();  // Build the table before any concurrent use.
}

double LikelihoodFieldModel::Alpha(bool length_surface_visible, bool width_surface_visible) const {
  const Geometry g = MakeGeometry(options_);
  const double delta = options_.surface_thickness_m;
  const double area0 = 2.0 * g.xs * delta;
  const double area1 = (g.ys + (length_surface_visible ? g.yi : g.ys)) * delta;
  const double area2 = 4.0 * g.xi * g.yi;
  const double area3 = 4.0 * (g.xo * g.yo - g.xs * g.ys);
  double sum = options_.c2_inside * options_.c2_inside * area2 + options_.c3_outside * options_.c3_outside * area3;
  if (length_surface_visible) sum += options_.c0_length_surface * options_.c0_length_surface * area0;
  if (width_surface_visible) sum += options_.c1_width_surface * options_.c1_width_surface * area1;
  return 1.0 / std::sqrt(sum);
}

RegionIntegrals LikelihoodFieldModel::Integrals(const Pose2& vehicle_map, const Eigen::Vector2d& point_map,
                                                const Eigen::Vector2d& viewpoint_map) const {
  const Geometry g = MakeGeometry(options_);
  const Pose2 vehicle_from_map = vehicle_map.Inverse();
  const Eigen::Vector2d viewpoint = vehicle_from_map.Apply(viewpoint_map);
  const Eigen::Vector2d q = vehicle_from_map.Apply(point_map);
  const int side_x = EdgeSide(viewpoint.x(), 0.5 * options_.length_m);
  const int side_y = EdgeSide(viewpoint.y(), 0.5 * options_.width_m);
  RegionIntegrals result;
  result.viewpoint_inside = side_x == 0 && side_y == 0;
  result.width_surface_visible = side_x != 0;
  result.length_surface_visible = side_y != 0;
  double i0 = 0, i1 = 0, i2 = 0, i3 = 0;
  const double inv_sqrt2_sigma = 1.0 / (std::sqrt(2.0) * options_.sigma_m);
  PointIntegrals(Table(), g, side_x < 0 ? -q.x() : q.x(), side_y < 0 ? -q.y() : q.y(), inv_sqrt2_sigma,
                 result.length_surface_visible, &i0, &i1, &i2, &i3);
  result.length_surface = result.length_surface_visible ? i0 : 0.0;
  result.width_surface = result.width_surface_visible ? i1 : 0.0;
  result.inside = i2;
  result.outside = i3;
  return result;
}

double LikelihoodFieldModel::LogLikelihood(const Pose2& vehicle_map, const ScanEvidence& evidence) const {
  const Geometry g = MakeGeometry(options_);
  const double c = std::cos(vehicle_map.yaw_rad);
  const double s = std::sin(vehicle_map.yaw_rad);
  const Eigen::Vector2d offset = evidence.viewpoint_map_m - Eigen::Vector2d(vehicle_map.x_m, vehicle_map.y_m);
  const double vx = c * offset.x() + s * offset.y();
  const double vy = -s * offset.x() + c * offset.y();
  const int side_x = EdgeSide(vx, 0.5 * options_.length_m);
  const int side_y = EdgeSide(vy, 0.5 * options_.width_m);
  if (side_x == 0 && side_y == 0) return kImpossibleLogLikelihood;
  const double flip_x = side_x < 0 ? -1.0 : 1.0;
  const double flip_y = side_y < 0 ? -1.0 : 1.0;
  const double alpha = Alpha(side_y != 0, side_x != 0);
  const double w0 = side_y != 0 ? alpha * options_.c0_length_surface : 0.0;
  const double w1 = side_x != 0 ? alpha * options_.c1_width_surface : 0.0;
  const double w2 = alpha * options_.c2_inside;
  const double w3 = alpha * options_.c3_outside;
  const double cull_x = g.xo + kCullSigmas * options_.sigma_m;
  const double cull_y = g.yo + kCullSigmas * options_.sigma_m;
  const double inv_sqrt2_sigma = 1.0 / (std::sqrt(2.0) * options_.sigma_m);
  const ErfTable& table = Table();
  double sum = 0.0;
  for (const Eigen::Vector2d& p : evidence.points_map_m) {
    const double dx = p.x() - vehicle_map.x_m;
    const double dy = p.y() - vehicle_map.y_m;
    const double qx = flip_x * (c * dx + s * dy);
    const double qy = flip_y * (-s * dx + c * dy);
    if (std::abs(qx) > cull_x || std::abs(qy) > cull_y) continue;
    double i0, i1, i2, i3;
    PointIntegrals(table, g, qx, qy, inv_sqrt2_sigma, side_y != 0, &i0, &i1, &i2, &i3);
    sum += w0 * i0 + w1 * i1 + w2 * i2 + w3 * i3;
  }
  return sum;
}

}  // namespace rackscan::vehicle_detection
