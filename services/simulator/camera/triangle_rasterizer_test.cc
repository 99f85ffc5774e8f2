#include "services/simulator/camera/triangle_rasterizer.h"

#include <array>
#include <cmath>
#include <random>
#include <set>

#include "gtest/gtest.h"

namespace rackscan::sim {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;
constexpr double kFocalPx = 32.0;
constexpr double kCx = 31.5;
constexpr double kCy = 23.5;
constexpr double kNearM = 0.05;

TriangleRasterizer MakeRasterizer() { return TriangleRasterizer(kWidth, kHeight, kFocalPx, kFocalPx, kCx, kCy, kNearM); }

// The camera-frame point at depth z that projects to pixel coordinates (u, v).
Eigen::Vector3d Unproject(double u, double v, double z) {
  return Eigen::Vector3d((u - kCx) / kFocalPx * z, (v - kCy) / kFocalPx * z, z);
}

CameraPlane FrontoParallelPlane(double z) {
  CameraPlane plane;
  plane.normal = Eigen::Vector3d(0.0, 0.0, -1.0);
  plane.offset = -z;
  return plane;
}

int CountFace(const TriangleRasterizer& rasterizer, int32_t face_id) {
  int count = 0;
  for (int32_t id : rasterizer.face_ids()) count += id == face_id;
  return count;
}

TEST(TriangleRasterizerTest, ARectangleCoversExactlyThePixelCentresInsideIt) {
  TriangleRasterizer rasterizer = MakeRasterizer();
  // Corners between pixel centres: columns 10..19 and rows 5..14 are inside.
  const double z = 4.0;
  const std::array<Eigen::Vector3d, 4> quad = {Unproject(9.5, 4.5, z), Unproject(19.5, 4.5, z),
                                               Unproject(19.5, 14.5, z), Unproject(9.5, 14.5, z)};
  const int64_t covered = rasterizer.RasterizePolygon(quad.data(), 4, FrontoParallelPlane(z), 7);
  EXPECT_EQ(covered, 100);
  EXPECT_EQ(CountFace(rasterizer, 7), 100);
  EXPECT_EQ(rasterizer.face_ids()[5 * kWidth + 10], 7);
  EXPECT_EQ(rasterizer.face_ids()[14 * kWidth + 19], 7);
  EXPECT_EQ(rasterizer.face_ids()[4 * kWidth + 10], -1);
  EXPECT_EQ(rasterizer.face_ids()[5 * kWidth + 20], -1);
  EXPECT_NEAR(rasterizer.inverse_depth()[10 * kWidth + 15], 1.0 / z, 1e-6);
}

TEST(TriangleRasterizerTest, PolygonsSharingEdgesCoverEveryPixelExactlyOnce) {
  // A random convex-ish fan of triangles around a centre tiles a disc; the shared edges must neither leave
  // holes nor double-count: the total coverage equals the number of distinct pixels written.
  std::mt19937 random(5);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  TriangleRasterizer rasterizer = MakeRasterizer();
  const double z = 3.0;
  const Eigen::Vector2d centre(31.3 + jitter(random), 23.7 + jitter(random));
  constexpr int kSpokes = 17;
  std::array<Eigen::Vector2d, kSpokes> rim;
  for (int k = 0; k < kSpokes; ++k) {
    const double angle = 2.0 * M_PI * k / kSpokes + 0.1 * jitter(random);
    rim[k] = centre + (18.0 + 4.0 * jitter(random)) * Eigen::Vector2d(std::cos(angle), std::sin(angle));
  }
  int64_t total = 0;
  for (int k = 0; k < kSpokes; ++k) {
    const Eigen::Vector2d& a = rim[k];
    const Eigen::Vector2d& b = rim[(k + 1) % kSpokes];
    const std::array<Eigen::Vector3d, 3> triangle = {Unproject(centre.x(), centre.y(), z), Unproject(a.x(), a.y(), z),
                                                     Unproject(b.x(), b.y(), z)};
    total += rasterizer.RasterizePolygon(triangle.data(), 3, FrontoParallelPlane(z), k);
  }
  int written = 0;
  for (int32_t id : rasterizer.face_ids()) written += id >= 0;
  // Independently: pixel centres inside some triangle of the fan (closed test, so centres on inner edges count).
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  int inside = 0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const Eigen::Vector2d p(u, v);
      for (int k = 0; k < kSpokes; ++k) {
        const Eigen::Vector2d& a = rim[k];
        const Eigen::Vector2d& b = rim[(k + 1) % kSpokes];
        if (cross(centre, a, p) >= 0.0 && cross(a, b, p) >= 0.0 && cross(b, centre, p) >= 0.0) {
          ++inside;
          break;
        }
      }
    }
  }
  EXPECT_GT(written, 600);
  EXPECT_EQ(total, written);  // no pixel covered twice
  EXPECT_EQ(written, inside);  // no cracks along the shared edges
}

TEST(TriangleRasterizerTest, TheNearerPolygonWinsWhateverTheDrawingOrder) {
  for (bool near_first : {true, false}) {
    TriangleRasterizer rasterizer = MakeRasterizer();
    const std::array<Eigen::Vector3d, 4> near_quad = {Unproject(0, 0, 2.0), Unproject(40, 0, 2.0), Unproject(40, 40, 2.0),
                                                      Unproject(0, 40, 2.0)};
    const std::array<Eigen::Vector3d, 4> far_quad = {Unproject(20, 0, 5.0), Unproject(63, 0, 5.0),
                                                     Unproject(63, 40, 5.0), Unproject(20, 40, 5.0)};
    if (near_first) rasterizer.RasterizePolygon(near_quad.data(), 4, FrontoParallelPlane(2.0), 1);
    rasterizer.RasterizePolygon(far_quad.data(), 4, FrontoParallelPlane(5.0), 2);
    if (!near_first) rasterizer.RasterizePolygon(near_quad.data(), 4, FrontoParallelPlane(2.0), 1);
    EXPECT_EQ(rasterizer.face_ids()[20 * kWidth + 30], 1) << "near_first=" << near_first;
    EXPECT_EQ(rasterizer.face_ids()[20 * kWidth + 50], 2) << "near_first=" << near_first;
  }
}

TEST(TriangleRasterizerTest, APolygonBehindTheCameraCoversNothing) {
  TriangleRasterizer rasterizer = MakeRasterizer();
  const std::array<Eigen::Vector3d, 3> triangle = {Eigen::Vector3d(-1, -1, -2), Eigen::Vector3d(1, -1, -2),
                                                   Eigen::Vector3d(0, 1, -2)};
  EXPECT_EQ(rasterizer.RasterizePolygon(triangle.data(), 3, FrontoParallelPlane(-2.0), 0), 0);
  EXPECT_EQ(CountFace(rasterizer, 0), 0);
}

TEST(TriangleRasterizerTest, AHugeFloorCrossingTheNearPlaneIsClippedAndFillsTheLowerImage) {
  // The plane y = 1 (1 m below the camera, OpenCV y down), 10 km on a side, partly behind the camera.
  TriangleRasterizer rasterizer = MakeRasterizer();
  const double extent = 1e4;
  const std::array<Eigen::Vector3d, 4> floor = {Eigen::Vector3d(-extent, 1.0, -extent), Eigen::Vector3d(extent, 1.0, -extent),
                                                Eigen::Vector3d(extent, 1.0, extent), Eigen::Vector3d(-extent, 1.0, extent)};
  CameraPlane plane;
  plane.normal = Eigen::Vector3d(0.0, -1.0, 0.0);
  plane.offset = -1.0;
  const int64_t covered = rasterizer.RasterizePolygon(floor.data(), 4, plane, 3);
  // Everything below the horizon row (v > cy) sees the floor; nothing above it.
  EXPECT_EQ(covered, (kHeight / 2) * kWidth);
  EXPECT_EQ(rasterizer.face_ids()[(kHeight - 1) * kWidth], 3);
  EXPECT_EQ(rasterizer.face_ids()[(kHeight / 2 - 1) * kWidth + 5], -1);
  // Depth on the floor: a pixel at row v sees the floor at z = fy / (v - cy).
  const int row = kHeight - 1;
  EXPECT_NEAR(rasterizer.inverse_depth()[row * kWidth + 10], (row - kCy) / kFocalPx, 1e-5);
}

}  // namespace
}  // namespace rackscan::sim
