#include "services/simulator/camera/triangle_rasterizer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rackscan::sim {
namespace {

// Sub-pixel precision of the fixed-point vertex coordinates.
constexpr int kSubPixelBits = 8;
constexpr int64_t kSubPixelScale = int64_t{1} << kSubPixelBits;
// Projected coordinates are kept within +-kGuardBandPx of the image so that the 64-bit edge functions
// (products of two coordinate differences of 2^(19 + 8 + 1) bits) cannot overflow.
constexpr double kGuardBandPx = 524288.0;  // 2^19
// Clipping each of the five planes adds at most one vertex to the polygon.
constexpr int kMaxInputVertices = 8;
constexpr int kMaxClippedVertices = kMaxInputVertices + 5;
constexpr int kTileShift = 3;  // 8x8 pixel occlusion tiles
constexpr int kTileSize = 1 << kTileShift;

// A half-space a . p + b >= 0 in the camera frame.
struct HalfSpace {
  Eigen::Vector3d a;
  double b;
  double Distance(const Eigen::Vector3d& p) const { return a.dot(p) + b; }
};

// Sutherland-Hodgman against one half-space. Returns the new vertex count.
int ClipAgainst(const HalfSpace& half_space, const Eigen::Vector3d* in, int count, Eigen::Vector3d* out) {
  int out_count = 0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d& current = in[i];
    const Eigen::Vector3d& next = in[(i + 1) % count];
    const double d_current = half_space.Distance(current);
    const double d_next = half_space.Distance(next);
    if (d_current >= 0.0) out[out_count++] = current;
    if ((d_current >= 0.0) != (d_next >= 0.0)) {
      const double t = d_current / (d_current - d_next);
      out[out_count++] = current + t * (next - current);
    }
  }
  return out_count;
}

// floor(numerator / denominator) for denominator > 0.
int64_t FloorDiv(int64_t numerator, int64_t denominator) {
  int64_t quotient = numerator / denominator;
  if ((numerator % denominator != 0) && (numerator < 0)) --quotient;
  return quotient;
}

int64_t CeilDiv(int64_t numerator, int64_t denominator) { return -FloorDiv(-numerator, denominator); }

// floor(value / divisor) for value = first + k * step, k = 0, 1, 2, ..., advanced by Step() without dividing.
struct FloorDivStepper {
  int64_t quotient = 0;
  int64_t remainder = 0;  // in [0, divisor)
  int64_t quotient_step = 0;
  int64_t remainder_step = 0;  // in [0, divisor)
  int64_t divisor = 1;

  void Init(int64_t first, int64_t step, int64_t positive_divisor) {
    divisor = positive_divisor;
    quotient = FloorDiv(first, divisor);
    remainder = first - quotient * divisor;
    quotient_step = FloorDiv(step, divisor);
    remainder_step = step - quotient_step * divisor;
  }
  void Step() {
    quotient += quotient_step;
    remainder += remainder_step;
    if (remainder >= divisor) {
      remainder -= divisor;
      ++quotient;
    }
  }
};

// The z-buffer update of one span: branch-free so that it vectorises.
void DepthTestSpan(float first_inv_z, float inv_z_step, int count, int32_t face_id, float* __restrict depth,
                   int32_t* __restrict ids) {
  for (int k = 0; k < count; ++k) {
    const float inv_z = first_inv_z + inv_z_step * static_cast<float>(k);
    const float old = depth[k];
    const int32_t mask = -static_cast<int32_t>(inv_z > old);
    depth[k] = inv_z > old ? inv_z : old;
    ids[k] = (face_id & mask) | (ids[k] & ~mask);
  }
}

// Round to nearest for the fixed-point snap (std::llround is a library call).
inline int64_t RoundToInt64(double x) { return static_cast<int64_t>(x >= 0.0 ? x + 0.5 : x - 0.5); }

}  // namespace

TriangleRasterizer::TriangleRasterizer(int width, int height, double fx, double fy, double cx, double cy,
                                       double near_plane_m)
    : width_(width),
      height_(height),
      fx_(fx),
      fy_(fy),
      cx_(cx),
      cy_(cy),
      near_plane_m_(near_plane_m),
      inverse_depth_(static_cast<size_t>(width) * height, 0.0f),
      face_ids_(static_cast<size_t>(width) * height, -1),
      tiles_x_((width + kTileSize - 1) / kTileSize),
      tiles_y_((height + kTileSize - 1) / kTileSize),
      tile_farthest_inv_z_(static_cast<size_t>(tiles_x_) * tiles_y_, 0.0f),
      tile_dirty_(static_cast<size_t>(tiles_x_) * tiles_y_, 0) {}

void TriangleRasterizer::Clear() {
  std::fill(inverse_depth_.begin(), inverse_depth_.end(), 0.0f);
  std::fill(face_ids_.begin(), face_ids_.end(), -1);
  std::fill(tile_farthest_inv_z_.begin(), tile_farthest_inv_z_.end(), 0.0f);
  std::fill(tile_dirty_.begin(), tile_dirty_.end(), 0);
}

bool TriangleRasterizer::IsRectOccluded(int x0, int y0, int x1, int y1, float nearest_inv_z) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, width_ - 1);
  y1 = std::min(y1, height_ - 1);
  if (x0 > x1 || y0 > y1) return true;  // nothing of it inside the image
  for (int ty = y0 >> kTileShift; ty <= (y1 >> kTileShift); ++ty) {
    for (int tx = x0 >> kTileShift; tx <= (x1 >> kTileShift); ++tx) {
      const size_t tile = static_cast<size_t>(ty) * tiles_x_ + tx;
      if (tile_dirty_[tile]) {
        float farthest = std::numeric_limits<float>::max();
        const int row_end = std::min(height_, (ty + 1) * kTileSize);
        const int column_begin = tx * kTileSize;
        const int column_end = std::min(width_, column_begin + kTileSize);
        for (int row = ty * kTileSize; row < row_end; ++row) {
          const float* depth = inverse_depth_.data() + static_cast<size_t>(row) * width_;
          for (int column = column_begin; column < column_end; ++column) farthest = std::min(farthest, depth[column]);
        }
        tile_farthest_inv_z_[tile] = farthest;
        tile_dirty_[tile] = 0;
      }
      if (tile_farthest_inv_z_[tile] < nearest_inv_z) return false;
    }
  }
  return true;
}

int TriangleRasterizer::ClipToFrustum(const Eigen::Vector3d* in, int count, Eigen::Vector3d* out) const {
  Eigen::Vector3d scratch_a[kMaxClippedVertices];
  Eigen::Vector3d scratch_b[kMaxClippedVertices];
  std::copy(in, in + count, scratch_a);
  Eigen::Vector3d* current = scratch_a;
  Eigen::Vector3d* next = scratch_b;

  const HalfSpace near_plane{Eigen::Vector3d(0.0, 0.0, 1.0), -near_plane_m_};
  bool needs_near = false;
  for (int i = 0; i < count; ++i) needs_near |= current[i].z() < near_plane_m_;
  if (needs_near) {
    count = ClipAgainst(near_plane, current, count, next);
    std::swap(current, next);
  }
  if (count >= 3) {
    const HalfSpace guard[4] = {
        {Eigen::Vector3d(fx_, 0.0, cx_ + kGuardBandPx), 0.0},   // u >= -guard
        {Eigen::Vector3d(-fx_, 0.0, kGuardBandPx - cx_), 0.0},  // u <= guard
        {Eigen::Vector3d(0.0, fy_, cy_ + kGuardBandPx), 0.0},   // v >= -guard
        {Eigen::Vector3d(0.0, -fy_, kGuardBandPx - cy_), 0.0},  // v <= guard
    };
    for (const HalfSpace& plane : guard) {
      bool outside = false;
      for (int i = 0; i < count; ++i) outside |= plane.Distance(current[i]) < 0.0;
      if (!outside) continue;
      count = ClipAgainst(plane, current, count, next);
      std::swap(current, next);
      if (count < 3) break;
    }
  }
  if (count < 3) return 0;
  std::copy(current, current + count, out);
  return count;
}

int64_t TriangleRasterizer::RasterizePolygon(const Eigen::Vector3d* vertices, int vertex_count,
                                             const CameraPlane& plane, int32_t face_id, float depth_scale) {
  if (vertex_count < 3 || vertex_count > kMaxInputVertices || plane.offset == 0.0) return 0;
  Eigen::Vector3d clipped[kMaxClippedVertices];
  const int count = ClipToFrustum(vertices, vertex_count, clipped);
  if (count < 3) return 0;

  // 1/z on the plane n . p = offset, with p = z * ((u - cx) / fx, (v - cy) / fy, 1).
  const Eigen::Vector3d& n = plane.normal;
  const double scale = depth_scale / plane.offset;
  const float inv_z_du = static_cast<float>(n.x() / fx_ * scale);
  const float inv_z_dv = static_cast<float>(n.y() / fy_ * scale);
  const float inv_z_0 = static_cast<float>((n.z() - n.x() * cx_ / fx_ - n.y() * cy_ / fy_) * scale);

  FixedPoint projected[kMaxClippedVertices];
  for (int i = 0; i < count; ++i) {
    const double inv_z = 1.0 / clipped[i].z();
    projected[i].x = RoundToInt64((fx_ * clipped[i].x() * inv_z + cx_) * kSubPixelScale);
    projected[i].y = RoundToInt64((fy_ * clipped[i].y() * inv_z + cy_) * kSubPixelScale);
  }
  int64_t covered = 0;
  for (int i = 1; i + 1 < count; ++i) {
    covered += RasterizeTriangle(projected[0], projected[i], projected[i + 1], inv_z_du, inv_z_dv, inv_z_0, face_id);
  }
  return covered;
}

int64_t TriangleRasterizer::RasterizeTriangle(const FixedPoint& a, const FixedPoint& b_in, const FixedPoint& c_in,
                                              float inv_z_du, float inv_z_dv, float inv_z_0, int32_t face_id) {
  FixedPoint v[3] = {a, b_in, c_in};
  const int64_t area2 = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[2].x - v[0].x) * (v[1].y - v[0].y);
  if (area2 == 0) return 0;
  if (area2 < 0) std::swap(v[1], v[2]);

  const int64_t min_y = std::min({v[0].y, v[1].y, v[2].y});
  const int64_t max_y = std::max({v[0].y, v[1].y, v[2].y});
  const int64_t min_x = std::min({v[0].x, v[1].x, v[2].x});
  const int64_t max_x = std::max({v[0].x, v[1].x, v[2].x});
  const int64_t row_begin = std::max<int64_t>(0, CeilDiv(min_y, kSubPixelScale));
  const int64_t row_end = std::min<int64_t>(height_ - 1, FloorDiv(max_y, kSubPixelScale));
  const int64_t column_begin = std::max<int64_t>(0, CeilDiv(min_x, kSubPixelScale));
  const int64_t column_end = std::min<int64_t>(width_ - 1, FloorDiv(max_x, kSubPixelScale));
  if (row_begin > row_end || column_begin > column_end) return 0;

  // Edge functions E(p) = A * x + B * y + C, positive inside; a pixel centre exactly on an edge belongs to the
  // triangle whose edge "owns" it (top-left rule), encoded as the bias E >= bias.
  struct Edge {
    int64_t a, b, c, bias;
  };
  Edge edges[3];
  for (int i = 0; i < 3; ++i) {
    const FixedPoint& p = v[i];
    const FixedPoint& q = v[(i + 1) % 3];
    Edge& edge = edges[i];
    edge.a = p.y - q.y;
    edge.b = q.x - p.x;
    edge.c = (q.y - p.y) * p.x - (q.x - p.x) * p.y;
    const bool owns_ties = edge.a > 0 || (edge.a == 0 && edge.b > 0);
    edge.bias = owns_ties ? 0 : 1;
  }

  // Per edge, the span limit of each row is floor((E_row - bias) / |A|) (negated for left limits), stepped
  // from row to row exactly with integer adds instead of one division per row.
  FloorDivStepper limits[3];
  for (int i = 0; i < 3; ++i) {
    const Edge& edge = edges[i];
    const int64_t a_step = edge.a * kSubPixelScale;  // change of E per pixel column
    if (a_step == 0) continue;
    const int64_t first = edge.b * (row_begin * kSubPixelScale) + edge.c - edge.bias;
    limits[i].Init(first, edge.b * kSubPixelScale, a_step > 0 ? a_step : -a_step);
  }

  int64_t covered = 0;
  for (int64_t row = row_begin; row <= row_end; ++row) {
    int64_t lo = column_begin;
    int64_t hi = column_end;
    for (int i = 0; i < 3; ++i) {
      const Edge& edge = edges[i];
      if (edge.a > 0) {
        lo = std::max(lo, -limits[i].quotient);
      } else if (edge.a < 0) {
        hi = std::min(hi, limits[i].quotient);
      } else if (edge.b * (row * kSubPixelScale) + edge.c < edge.bias) {
        hi = lo - 1;
      }
      limits[i].Step();
    }
    if (lo > hi) continue;
    covered += hi - lo + 1;
    const size_t row_offset = static_cast<size_t>(row) * width_;
    float* depth_row = inverse_depth_.data() + row_offset;
    int32_t* id_row = face_ids_.data() + row_offset;
    const float row_inv_z = inv_z_0 + inv_z_dv * static_cast<float>(row);
    DepthTestSpan(row_inv_z + inv_z_du * static_cast<float>(lo), inv_z_du, static_cast<int>(hi - lo + 1), face_id,
                  depth_row + lo, id_row + lo);
  }
  if (covered > 0) {
    // The tiles under the triangle's bounding rectangle may have changed.
    for (int64_t tile_row = row_begin >> kTileShift; tile_row <= (row_end >> kTileShift); ++tile_row) {
      uint8_t* dirty = tile_dirty_.data() + static_cast<size_t>(tile_row) * tiles_x_;
      std::fill(dirty + (column_begin >> kTileShift), dirty + (column_end >> kTileShift) + 1, uint8_t{1});
    }
  }
  return covered;
}

}  // namespace rackscan::sim
