#ifndef RACKSCAN_SERVICES_SIMULATOR_RAY_CASTER_H_
#define RACKSCAN_SERVICES_SIMULATOR_RAY_CASTER_H_

// Exact ray casting against a Scene (floor plane z = 0 plus oriented cuboids that are yawed about +z only).
//
// Acceleration: the static primitives are bucketed in a uniform 2D grid over the floor plan. A spinning
// lidar's rays come in vertical fans (one azimuth, many elevations), and all rays of a fan cross the same
// grid cells and the same cuboid footprints, so CastFan() walks the grid once per fan (2D DDA), clips each
// footprint once, and then only resolves the height interval per ray, for the rays whose slope can reach the
// cuboid (binary search over the sorted slopes). The walk stops as soon as every ray of the fan has a hit
// nearer than the current cell. A handful of moving primitives (vehicles) are passed per call and tested
// against every fan directly.
//
// Threading: a SceneRayCaster is immutable after Create() and can be shared; each thread needs its own
// RayCastScratch.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "services/simulator/scene.h"

namespace rackscan::sim {

// Hit target codes besides primitive indices.
inline constexpr int32_t kHitNone = -2;
inline constexpr int32_t kHitFloor = -1;

struct RayHit {
  // kHitNone, kHitFloor, an index into the static scene's primitives, or static_size + k for the k-th
  // dynamic primitive of the call.
  int32_t target = kHitNone;
  double range_m = 0.0;             // along the ray (3D), metres; meaningless for kHitNone
  Eigen::Vector3f normal_world = Eigen::Vector3f::UnitZ();  // outward normal of the surface hit
};

// A vertical fan of rays from one origin at one world azimuth.
struct RayFan {
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();  // world frame
  double azimuth_rad = 0.0;                            // world frame, counter-clockwise from +x
  // tan(elevation) of each ray, sorted ascending (strictly increasing is not required).
  absl::Span<const double> slopes;
  // Optional, per ray: sqrt(1 + slope^2) (= 1 / cos(elevation)) and 1 / slope (+-inf for 0). Empty = computed
  // here; a lidar passes them precomputed.
  absl::Span<const double> secants;
  absl::Span<const double> inverse_slopes;
  double max_range_m = 120.0;  // along each ray (3D)
};

// Per-thread working memory for the caster (mailboxes, candidate lists). Reuse it across calls.
struct RayCastScratch {
  std::vector<uint32_t> mailbox;
  uint32_t stamp = 0;
  std::vector<double> best_r;
};

struct RayCasterOptions {
  double cell_size_m = 0.5;  // grid cell side in the floor plan
};

class SceneRayCaster {
 private:
  struct Prim {
    double cx, cy, cos_yaw, sin_yaw, hx, hy, z_min, z_max;
  };

 public:
  // Moving primitives of one instant, prepared once for many fans (see PrepareDynamic).
  class DynamicSet {
   public:
    size_t size() const { return prims_.size(); }

   private:
    friend class SceneRayCaster;
    std::vector<Prim> prims_;
    double z_top_m_ = 0.0;
  };

  // INVALID_ARGUMENT for a non-positive cell size, non-finite or negative-size cuboids, or an empty floor.
  static absl::StatusOr<SceneRayCaster> Create(const Scene& static_scene, const RayCasterOptions& options = {});

  // Casts every ray of the fan; hits->size() becomes fan.slopes.size(). `dynamic` are extra cuboids for this
  // call only (e.g. vehicles at this instant). A ray that leaves the scene or passes max_range_m gets
  // kHitNone. The floor counts only inside [floor_min, floor_max].
  void CastFan(const RayFan& fan, absl::Span<const ScenePrimitive> dynamic, RayCastScratch* scratch,
               std::vector<RayHit>* hits) const;
  // The same with the moving primitives prepared once (faster when many fans share them).
  DynamicSet PrepareDynamic(absl::Span<const ScenePrimitive> dynamic) const;
  void CastFan(const RayFan& fan, const DynamicSet& dynamic, RayCastScratch* scratch,
               std::vector<RayHit>* hits) const;

  // One ray in any direction (unit or not), for tests and probes; same conventions as CastFan.
  RayHit CastRay(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& direction, double max_range_m,
                 absl::Span<const ScenePrimitive> dynamic, RayCastScratch* scratch) const;

  size_t num_static() const { return prims_.size(); }
  const Scene& scene() const { return scene_; }

 private:
  struct FootprintHit {
    double r_in, r_out;
    double nx, ny;  // world normal of the side face the line enters through (zero if it starts inside)
  };
  static Prim MakePrim(const Cuboid& cuboid);
  // Clips the horizontal line origin + r * (dx, dy) (unit) against a footprint; false if missed.
  static bool ClipFootprint(const Prim& p, double ox, double oy, double dx, double dy, FootprintHit* hit);
  // Resolves the rays of a fan against one primitive's footprint interval.
  static void ResolveRays(const Prim& p, const FootprintHit& f, int32_t target, double z0,
                          absl::Span<const double> slopes, double* best_r, RayHit* hits);

  SceneRayCaster() = default;
  Scene scene_;
  std::vector<Prim> prims_;
  double z_top_m_ = 0.0;
  double cell_size_m_ = 0.5;
  Eigen::Vector2d grid_min_ = Eigen::Vector2d::Zero();
  int nx_ = 0;
  int ny_ = 0;
  std::vector<uint32_t> cell_offsets_;  // CSR: cell c holds cell_items_[offsets[c] .. offsets[c+1])
  std::vector<uint32_t> cell_items_;
};

// Reflectivity in 0..1 of a material for a lidar return.
float LidarReflectivity(Material material);

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_RAY_CASTER_H_
