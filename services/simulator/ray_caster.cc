#include "services/simulator/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kParallelEps = 1e-12;
constexpr double kMinHorizontalNorm = 1e-9;  // rays steeper than this are treated as vertical
constexpr size_t kMaxGridCells = 50'000'000;

}  // namespace

float LidarReflectivity(Material material) {
  switch (material) {
    case Material::kFloor: return 0.25f;
    case Material::kFloorMark: return 0.7f;
    case Material::kWall: return 0.4f;
    case Material::kRackUpright: return 0.3f;
    case Material::kRackBeam: return 0.55f;
    case Material::kCardboard: return 0.45f;
    case Material::kPallet: return 0.35f;
    case Material::kVehicle: return 0.5f;
    case Material::kClutter: return 0.4f;
  }
  return 0.3f;
}

SceneRayCaster::Prim SceneRayCaster::MakePrim(const Cuboid& c) {
  Prim p;
  p.cx = c.center_m.x();
  p.cy = c.center_m.y();
  p.cos_yaw = std::cos(c.yaw_rad);
  p.sin_yaw = std::sin(c.yaw_rad);
  p.hx = 0.5 * c.size_m.x();
  p.hy = 0.5 * c.size_m.y();
  p.z_min = c.center_m.z() - 0.5 * c.size_m.z();
  p.z_max = c.center_m.z() + 0.5 * c.size_m.z();
  return p;
}

absl::StatusOr<SceneRayCaster> SceneRayCaster::Create(const Scene& static_scene, const RayCasterOptions& options) {
  if (!std::isfinite(options.cell_size_m) || options.cell_size_m <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("cell_size_m must be > 0, got ", options.cell_size_m));
  }
  if (!static_scene.floor_min_m.allFinite() || !static_scene.floor_max_m.allFinite() ||
      (static_scene.floor_max_m.array() <= static_scene.floor_min_m.array()).any()) {
    return absl::InvalidArgumentError("the scene floor must have floor_max_m > floor_min_m in x and y");
  }
  SceneRayCaster caster;
  caster.scene_ = static_scene;
  caster.cell_size_m_ = options.cell_size_m;
  Eigen::Vector2d lo = static_scene.floor_min_m;
  Eigen::Vector2d hi = static_scene.floor_max_m;
  std::vector<Eigen::Vector4d> boxes;  // xmin, ymin, xmax, ymax per primitive
  for (size_t i = 0; i < static_scene.primitives.size(); ++i) {
    const Cuboid& c = static_scene.primitives[i].cuboid;
    if (!c.center_m.allFinite() || !c.size_m.allFinite() || !std::isfinite(c.yaw_rad) ||
        (c.size_m.array() < 0.0).any()) {
      return absl::InvalidArgumentError(absl::StrCat("primitive ", i, " has a non-finite or negative cuboid"));
    }
    const Prim p = MakePrim(c);
    caster.prims_.push_back(p);
    caster.z_top_m_ = std::max(caster.z_top_m_, p.z_max);
    const double ex = std::abs(p.cos_yaw) * p.hx + std::abs(p.sin_yaw) * p.hy;
    const double ey = std::abs(p.sin_yaw) * p.hx + std::abs(p.cos_yaw) * p.hy;
    boxes.emplace_back(p.cx - ex, p.cy - ey, p.cx + ex, p.cy + ey);
    lo = lo.cwiseMin(Eigen::Vector2d(p.cx - ex, p.cy - ey));
    hi = hi.cwiseMax(Eigen::Vector2d(p.cx + ex, p.cy + ey));
  }
  const double cell = options.cell_size_m;
  caster.grid_min_ = lo;
  caster.nx_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)));
  caster.ny_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)));
  if (static_cast<size_t>(caster.nx_) * static_cast<size_t>(caster.ny_) > kMaxGridCells) {
    return absl::InvalidArgumentError("the scene is too large for the chosen cell_size_m");
  }
  const size_t num_cells = static_cast<size_t>(caster.nx_) * static_cast<size_t>(caster.ny_);
  std::vector<uint32_t> counts(num_cells + 1, 0);
  auto cell_range = [&](const Eigen::Vector4d& b, int* x0, int* y0, int* x1, int* y1) {
    *x0 = std::clamp(static_cast<int>(std::floor((b[0] - lo.x()) / cell)), 0, caster.nx_ - 1);
    *y0 = std::clamp(static_cast<int>(std::floor((b[1] - lo.y()) / cell)), 0, caster.ny_ - 1);
    *x1 = std::clamp(static_cast<int>(std::floor((b[2] - lo.x()) / cell)), 0, caster.nx_ - 1);
    *y1 = std::clamp(static_cast<int>(std::floor((b[3] - lo.y()) / cell)), 0, caster.ny_ - 1);
  };
  for (const Eigen::Vector4d& b : boxes) {
    int x0, y0, x1, y1;
    cell_range(b, &x0, &y0, &x1, &y1);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) ++counts[static_cast<size_t>(y) * caster.nx_ + x + 1];
    }
  }
  for (size_t c = 1; c <= num_cells; ++c) counts[c] += counts[c - 1];
  caster.cell_offsets_ = counts;
  caster.cell_items_.resize(counts[num_cells]);
  std::vector<uint32_t> fill(counts.begin(), counts.end() - 1);
  for (size_t i = 0; i < boxes.size(); ++i) {
    int x0, y0, x1, y1;
    cell_range(boxes[i], &x0, &y0, &x1, &y1);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        caster.cell_items_[fill[static_cast<size_t>(y) * caster.nx_ + x]++] = static_cast<uint32_t>(i);
      }
    }
  }
  return caster;
}

bool SceneRayCaster::ClipFootprint(const Prim& p, double ox, double oy, double dx, double dy, FootprintHit* hit) {
  // The line in the primitive's frame.
  const double rx = ox - p.cx;
  const double ry = oy - p.cy;
  const double lox = p.cos_yaw * rx + p.sin_yaw * ry;
  const double loy = -p.sin_yaw * rx + p.cos_yaw * ry;
  const double ldx = p.cos_yaw * dx + p.sin_yaw * dy;
  const double ldy = -p.sin_yaw * dx + p.cos_yaw * dy;
  double r_in = -kInf;
  double r_out = kInf;
  int axis = -1;
  double sign = 0.0;
  if (std::abs(ldx) < kParallelEps) {
    if (lox < -p.hx || lox > p.hx) return false;
  } else {
    const double inv = 1.0 / ldx;
    double t0 = (-p.hx - lox) * inv;
    double t1 = (p.hx - lox) * inv;
    if (t0 > t1) std::swap(t0, t1);
    r_in = t0;
    r_out = t1;
    axis = 0;
    sign = ldx > 0 ? -1.0 : 1.0;
  }
  if (std::abs(ldy) < kParallelEps) {
    if (loy < -p.hy || loy > p.hy) return false;
  } else {
    const double inv = 1.0 / ldy;
    double t0 = (-p.hy - loy) * inv;
    double t1 = (p.hy - loy) * inv;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > r_in) {
      r_in = t0;
      axis = 1;
      sign = ldy > 0 ? -1.0 : 1.0;
    }
    r_out = std::min(r_out, t1);
  }
  if (r_out < 0.0 || r_in > r_out) return false;
  if (r_in <= 0.0) {
    hit->r_in = 0.0;
    hit->nx = 0.0;
    hit->ny = 0.0;
  } else {
    hit->r_in = r_in;
    // Local normal sign * e_axis, rotated to the world.
    const double lnx = axis == 0 ? sign : 0.0;
    const double lny = axis == 1 ? sign : 0.0;
    hit->nx = p.cos_yaw * lnx - p.sin_yaw * lny;
    hit->ny = p.sin_yaw * lnx + p.cos_yaw * lny;
  }
  hit->r_out = r_out;
  return true;
}

void SceneRayCaster::ResolveRays(const Prim& p, const FootprintHit& f, int32_t target, double z0,
                                 absl::Span<const double> slopes, double* best_r, RayHit* hits) {
  const size_t n = slopes.size();
  size_t first = 0;
  size_t last = n;
  if (f.r_in > 1e-6) {
    // Slopes that can reach the height band [z_min, z_max] somewhere on [r_in, r_out].
    const double inv_in = 1.0 / f.r_in;
    const double inv_out = 1.0 / f.r_out;
    const double lo_a = (p.z_min - z0) * inv_in;
    const double lo_b = (p.z_min - z0) * inv_out;
    const double hi_a = (p.z_max - z0) * inv_in;
    const double hi_b = (p.z_max - z0) * inv_out;
    const double s_lo = std::min(lo_a, lo_b);
    const double s_hi = std::max(hi_a, hi_b);
    first = static_cast<size_t>(std::lower_bound(slopes.begin(), slopes.end(), s_lo) - slopes.begin());
    last = static_cast<size_t>(std::upper_bound(slopes.begin(), slopes.end(), s_hi) - slopes.begin());
  }
  for (size_t j = first; j < last; ++j) {
    if (best_r[j] <= f.r_in) continue;
    const double m = slopes[j];
    double enter = f.r_in;
    double leave = f.r_out;
    float nz = 0.0f;
    const double z_in = z0 + m * f.r_in;
    if (m == 0.0) {
      if (z0 < p.z_min || z0 > p.z_max) continue;
    } else {
      double r_zmin = (p.z_min - z0) / m;
      double r_zmax = (p.z_max - z0) / m;
      if (m > 0.0) {
        if (z_in < p.z_min) {
          enter = r_zmin;
          nz = -1.0f;
        }
        leave = std::min(leave, r_zmax);
      } else {
        if (z_in > p.z_max) {
          enter = r_zmax;
          nz = 1.0f;
        }
        leave = std::min(leave, r_zmin);
      }
    }
    if (enter > leave || enter >= best_r[j]) continue;
    best_r[j] = enter;
    RayHit& hit = hits[j];
    hit.target = target;
    if (nz != 0.0f) {
      hit.normal_world = Eigen::Vector3f(0.0f, 0.0f, nz);
    } else {
      hit.normal_world = Eigen::Vector3f(static_cast<float>(f.nx), static_cast<float>(f.ny), 0.0f);
    }
  }
}

SceneRayCaster::DynamicSet SceneRayCaster::PrepareDynamic(absl::Span<const ScenePrimitive> dynamic) const {
  DynamicSet set;
  set.z_top_m_ = z_top_m_;
  for (const ScenePrimitive& d : dynamic) {
    set.prims_.push_back(MakePrim(d.cuboid));
    set.z_top_m_ = std::max(set.z_top_m_, set.prims_.back().z_max);
  }
  return set;
}

void SceneRayCaster::CastFan(const RayFan& fan, absl::Span<const ScenePrimitive> dynamic, RayCastScratch* scratch,
                             std::vector<RayHit>* hits) const {
  CastFan(fan, PrepareDynamic(dynamic), scratch, hits);
}

void SceneRayCaster::CastFan(const RayFan& fan, const DynamicSet& dynamic, RayCastScratch* scratch,
                             std::vector<RayHit>* hits) const {
  const size_t n = fan.slopes.size();
  hits->assign(n, RayHit{});
  if (n == 0) return;
  if (scratch->mailbox.size() != prims_.size()) {
    scratch->mailbox.assign(prims_.size(), 0);
    scratch->stamp = 0;
  }
  if (++scratch->stamp == 0) {
    std::fill(scratch->mailbox.begin(), scratch->mailbox.end(), 0);
    scratch->stamp = 1;
  }
  const uint32_t stamp = scratch->stamp;
  scratch->best_r.resize(n);
  double* best_r = scratch->best_r.data();
  const double ox = fan.origin_m.x();
  const double oy = fan.origin_m.y();
  const double z0 = fan.origin_m.z();
  const double dx = std::cos(fan.azimuth_rad);
  const double dy = std::sin(fan.azimuth_rad);

  // Per ray: the horizontal distance limit (range, or leaving above everything), and the floor.
  const double z_top = dynamic.z_top_m_;
  const bool have_secants = fan.secants.size() == n;
  const bool have_inverse = fan.inverse_slopes.size() == n;
  const double floor_x0 = scene_.floor_min_m.x();
  const double floor_x1 = scene_.floor_max_m.x();
  const double floor_y0 = scene_.floor_min_m.y();
  const double floor_y1 = scene_.floor_max_m.y();
  for (size_t j = 0; j < n; ++j) {
    const double m = fan.slopes[j];
    const double secant = have_secants ? fan.secants[j] : std::sqrt(1.0 + m * m);
    const double inverse = have_inverse ? fan.inverse_slopes[j] : 1.0 / m;
    double r_max = fan.max_range_m / secant;
    if (m > 0.0 && z0 <= z_top) r_max = std::min(r_max, (z_top - z0) * inverse + 1e-6);
    best_r[j] = r_max;
    if (m < 0.0 && z0 > 0.0) {
      const double r_floor = -z0 * inverse;
      const double fx = ox + r_floor * dx;
      const double fy = oy + r_floor * dy;
      if (r_floor <= r_max && fx >= floor_x0 && fx <= floor_x1 && fy >= floor_y0 && fy <= floor_y1) {
        best_r[j] = r_floor;
        (*hits)[j].target = kHitFloor;
      }
    }
  }
  const int32_t num_static = static_cast<int32_t>(prims_.size());
  for (size_t k = 0; k < dynamic.prims_.size(); ++k) {
    const Prim& p = dynamic.prims_[k];
    FootprintHit f;
    if (ClipFootprint(p, ox, oy, dx, dy, &f)) {
      ResolveRays(p, f, num_static + static_cast<int32_t>(k), z0, fan.slopes, best_r, hits->data());
    }
  }
  auto max_best = [&]() {
    double m = 0.0;
    for (size_t j = 0; j < n; ++j) m = std::max(m, best_r[j]);
    return m;
  };
  double needed_r = max_best();

  // 2D DDA over the grid from the origin (or from where the line enters the grid).
  const double cell = cell_size_m_;
  const double gx0 = grid_min_.x();
  const double gy0 = grid_min_.y();
  const double gx1 = gx0 + nx_ * cell;
  const double gy1 = gy0 + ny_ * cell;
  double r_start = 0.0;
  double r_end = needed_r;
  // Clip the line to the grid rectangle.
  {
    double t0 = 0.0;
    double t1 = r_end;
    auto clip = [&](double o, double d, double lo, double hi) {
      if (std::abs(d) < kParallelEps) return o >= lo && o <= hi;
      double a = (lo - o) / d;
      double b = (hi - o) / d;
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      return t0 <= t1;
    };
    if (!clip(ox, dx, gx0, gx1) || !clip(oy, dy, gy0, gy1)) return;
    r_start = t0;
    r_end = t1;
  }
  const double sx = ox + r_start * dx;
  const double sy = oy + r_start * dy;
  int cx = std::clamp(static_cast<int>(std::floor((sx - gx0) / cell)), 0, nx_ - 1);
  int cy = std::clamp(static_cast<int>(std::floor((sy - gy0) / cell)), 0, ny_ - 1);
  const int step_x = dx > 0 ? 1 : -1;
  const int step_y = dy > 0 ? 1 : -1;
  const double t_delta_x = std::abs(dx) > kParallelEps ? cell / std::abs(dx) : kInf;
  const double t_delta_y = std::abs(dy) > kParallelEps ? cell / std::abs(dy) : kInf;
  double t_max_x = kInf;
  double t_max_y = kInf;
  if (std::abs(dx) > kParallelEps) {
    const double next_x = gx0 + (cx + (dx > 0 ? 1 : 0)) * cell;
    t_max_x = (next_x - ox) / dx;
  }
  if (std::abs(dy) > kParallelEps) {
    const double next_y = gy0 + (cy + (dy > 0 ? 1 : 0)) * cell;
    t_max_y = (next_y - oy) / dy;
  }
  while (true) {
    const size_t c = static_cast<size_t>(cy) * nx_ + cx;
    bool updated = false;
    for (uint32_t k = cell_offsets_[c]; k < cell_offsets_[c + 1]; ++k) {
      const uint32_t index = cell_items_[k];
      if (scratch->mailbox[index] == stamp) continue;
      scratch->mailbox[index] = stamp;
      const Prim& p = prims_[index];
      FootprintHit f;
      if (!ClipFootprint(p, ox, oy, dx, dy, &f)) continue;
      if (f.r_in >= needed_r) continue;
      ResolveRays(p, f, static_cast<int32_t>(index), z0, fan.slopes, best_r, hits->data());
      updated = true;
    }
    if (updated) needed_r = max_best();
    const double r_cell_exit = std::min(t_max_x, t_max_y);
    if (r_cell_exit >= needed_r || r_cell_exit >= r_end) break;
    if (t_max_x < t_max_y) {
      cx += step_x;
      t_max_x += t_delta_x;
      if (cx < 0 || cx >= nx_) break;
    } else {
      cy += step_y;
      t_max_y += t_delta_y;
      if (cy < 0 || cy >= ny_) break;
    }
  }
  // Convert horizontal distances to ranges; rays that only reached their limit are misses.
  for (size_t j = 0; j < n; ++j) {
    RayHit& hit = (*hits)[j];
    if (hit.target == kHitNone) continue;
    hit.range_m = best_r[j] * (have_secants ? fan.secants[j] : std::sqrt(1.0 + fan.slopes[j] * fan.slopes[j]));
    if (hit.range_m > fan.max_range_m) hit.target = kHitNone;
  }
}

RayHit SceneRayCaster::CastRay(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& direction, double max_range_m,
                               absl::Span<const ScenePrimitive> dynamic, RayCastScratch* scratch) const {
  const double horizontal = std::hypot(direction.x(), direction.y());
  if (horizontal > kMinHorizontalNorm * direction.norm()) {
    const double slope = direction.z() / horizontal;
    RayFan fan;
    fan.origin_m = origin_m;
    fan.azimuth_rad = std::atan2(direction.y(), direction.x());
    fan.slopes = absl::MakeConstSpan(&slope, 1);
    fan.max_range_m = max_range_m;
    std::vector<RayHit> hits;
    CastFan(fan, dynamic, scratch, &hits);
    return hits[0];
  }
  // A vertical ray: brute force over the primitives whose footprint contains the origin.
  RayHit best;
  double best_range = max_range_m;
  const bool down = direction.z() < 0.0;
  auto consider = [&](const Prim& p, int32_t target) {
    const double rx = origin_m.x() - p.cx;
    const double ry = origin_m.y() - p.cy;
    const double lx = p.cos_yaw * rx + p.sin_yaw * ry;
    const double ly = -p.sin_yaw * rx + p.cos_yaw * ry;
    if (std::abs(lx) > p.hx || std::abs(ly) > p.hy) return;
    double range = 0.0;
    if (origin_m.z() >= p.z_min && origin_m.z() <= p.z_max) {
      range = 0.0;
    } else if (down && origin_m.z() > p.z_max) {
      range = origin_m.z() - p.z_max;
    } else if (!down && origin_m.z() < p.z_min) {
      range = p.z_min - origin_m.z();
    } else {
      return;
    }
    if (range < best_range) {
      best_range = range;
      best.target = target;
      best.range_m = range;
      best.normal_world = Eigen::Vector3f(0.0f, 0.0f, down ? 1.0f : -1.0f);
    }
  };
  for (size_t i = 0; i < prims_.size(); ++i) consider(prims_[i], static_cast<int32_t>(i));
  for (size_t k = 0; k < dynamic.size(); ++k) {
    consider(MakePrim(dynamic[k].cuboid), static_cast<int32_t>(prims_.size() + k));
  }
  if (down && origin_m.z() > 0.0 && origin_m.z() < best_range && origin_m.x() >= scene_.floor_min_m.x() &&
      origin_m.x() <= scene_.floor_max_m.x() && origin_m.y() >= scene_.floor_min_m.y() &&
      origin_m.y() <= scene_.floor_max_m.y()) {
    best.target = kHitFloor;
    best.range_m = origin_m.z();
    best.normal_world = Eigen::Vector3f::UnitZ();
  }
  return best;
}

}  // namespace rackscan::sim
