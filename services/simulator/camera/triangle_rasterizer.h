#ifndef RACKSCAN_SERVICES_SIMULATOR_CAMERA_TRIANGLE_RASTERIZER_H_
#define RACKSCAN_SERVICES_SIMULATOR_CAMERA_TRIANGLE_RASTERIZER_H_

// The z-buffer core of the camera renderer: clips planar convex polygons given in the camera frame at the near
// plane (and at a wide guard band, so fixed-point coordinates cannot overflow), and scan-converts them into an
// inverse-depth buffer plus a face-id buffer. Coverage follows the top-left fill rule on 8-bit sub-pixel
// fixed-point vertices, so polygons sharing an edge never leave cracks nor cover a pixel twice. A coarse
// farthest-depth tile map lets the caller skip objects hidden behind what is already drawn.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace rackscan::sim {

// The plane of a polygon in the camera frame, normal . p = offset, with offset != 0 (the camera is not on the
// plane). Inverse depth 1/z of the plane is then linear in pixel coordinates, which makes depth exact and
// perspective-correct for any polygon of that plane.
struct CameraPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 1.0;
};

class TriangleRasterizer {
 public:
  // Intrinsics as in PinholeCamera (OpenCV pixel centres at integer coordinates). width, height > 0.
  TriangleRasterizer(int width, int height, double fx, double fy, double cx, double cy, double near_plane_m);

  // Resets depth to "nothing" and ids to -1.
  void Clear();

  // Rasterizes the convex planar polygon `vertices` (camera frame, any winding, 3..8 vertices) lying on `plane`.
  // A pixel is written when it is covered and its inverse depth (scaled by depth_scale, < 1 pushes the
  // polygon back slightly, used to keep floor marks above the floor) beats the buffer. Returns the number of
  // pixels the polygon covers inside the image, whether or not they passed the depth test.
  int64_t RasterizePolygon(const Eigen::Vector3d* vertices, int vertex_count, const CameraPlane& plane,
                           int32_t face_id, float depth_scale = 1.0f);

  // True when every pixel of the pixel rectangle [x0, x1] x [y0, y1] (clamped to the image) already holds a
  // surface nearer than nearest_inv_z (an inverse depth, 1/metres): anything inside that rectangle no nearer
  // than that is hidden. Conservative (may say false for a hidden rectangle, never true for a visible one).
  // Uses a tile pyramid of the farthest depth per 8x8 tile, refreshed lazily for tiles written since.
  bool IsRectOccluded(int x0, int y0, int x1, int y1, float nearest_inv_z);

  int width() const { return width_; }
  int height() const { return height_; }
  // Row-major, width * height. Inverse camera depth 1/z in 1/metres, 0 where nothing was drawn.
  const std::vector<float>& inverse_depth() const { return inverse_depth_; }
  // Row-major, width * height. The face_id of the nearest polygon, -1 where nothing was drawn.
  const std::vector<int32_t>& face_ids() const { return face_ids_; }

 private:
  struct FixedPoint {
    int64_t x;
    int64_t y;
  };

  // Clips `polygon` (in place, through scratch buffers) to the near plane and the guard band.
  int ClipToFrustum(const Eigen::Vector3d* in, int count, Eigen::Vector3d* out) const;
  int64_t RasterizeTriangle(const FixedPoint& a, const FixedPoint& b, const FixedPoint& c, float inv_z_du,
                            float inv_z_dv, float inv_z_0, int32_t face_id);

  int width_;
  int height_;
  double fx_;
  double fy_;
  double cx_;
  double cy_;
  double near_plane_m_;
  std::vector<float> inverse_depth_;
  std::vector<int32_t> face_ids_;
  int tiles_x_;
  int tiles_y_;
  std::vector<float> tile_farthest_inv_z_;  // min inverse depth over the tile's pixels (0 = some pixel empty)
  std::vector<uint8_t> tile_dirty_;         // written since tile_farthest_inv_z_ was computed
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_CAMERA_TRIANGLE_RASTERIZER_H_
