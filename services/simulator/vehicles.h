#ifndef RACKSCAN_SERVICES_SIMULATOR_VEHICLES_H_
#define RACKSCAN_SERVICES_SIMULATOR_VEHICLES_H_

// The other moving vehicles (forklifts, tuggers, carts) of the warehouse: each follows its scripted closed
// route (world.h VehicleScript) with its speed profile, and yields to AGVs and to each other. Speed changes are bounded by the
// acceleration and braking limits, as on a real truck, so the ground-truth velocity is always the motion the
// vehicle makes: while an AGV lies within the yield distance plus the braking distance ahead of it along its
// route (the footprints it will sweep, so also round a corner), the vehicle brakes; an AGV within the stop
// distance ahead (one that stepped into its path) stops it at once.
// After standing still for `reverse_after_s` it turns round and drives its loop the other way (so head-on
// meetings in an aisle resolve). The other vehicles are obstacles in the same way as the AGVs (until
// 2026-12-21 they were not, and crossing routes drove trucks through each other).
//
// Also the shapes of vehicles as scene primitives, shared with the AGVs.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "common/geometry.h"
#include "services/simulator/route_path.h"
#include "services/simulator/scene.h"
#include "services/simulator/world.h"

namespace rackscan::sim {

// An oriented rectangle on the floor (for collision tests): centre, full length/width, yaw.
struct Footprint {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double length_m = 0.0;
  double width_m = 0.0;
  double yaw_rad = 0.0;
};

// True when the rectangles overlap by more than `tolerance_m` (separating axis test).
bool FootprintsOverlap(const Footprint& a, const Footprint& b, double tolerance_m = 0.0);
// The footprint of a cuboid.
Footprint FootprintOf(const Cuboid& cuboid);

// The pose, velocity and size of a moving vehicle at one instant (ground truth).
struct VehicleState {
  int32_t id = 0;
  std::string kind;  // "forklift", "tugger", "cart", "agv"
  Pose2 pose;        // world frame, the footprint centre, yaw = direction of travel's body axis
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();  // world frame
  double yaw_rate_radps = 0.0;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // footprint length, width and height
};

// The primitives (kind kVehicle, object_id = id) that draw a vehicle of `kind` with footprint centre `pose`;
// all lie inside the size_m box.
void AppendVehiclePrimitives(VehicleKind kind, int32_t id, const Pose2& pose, const Eigen::Vector3d& size_m,
                             const Eigen::Vector3f& color, std::vector<ScenePrimitive>* out);

struct TrafficOptions {
  double yield_distance_m = 1.5;  // free space a vehicle keeps in front of it to an AGV or vehicle, beyond its braking distance
  double stop_distance_m = 0.5;   // an AGV closer than this ahead stops the vehicle at once
  double acceleration_mps2 = 1.0;
  double braking_mps2 = 2.0;
  double reverse_after_s = 10.0;  // standing this long makes the vehicle turn round
};

class Traffic {
 public:
  // Places every scripted vehicle at its drawn start, moved on along its route past any vehicle placed before
  // it (and the stop distance around that one), so that no two start in one another.
  static absl::StatusOr<Traffic> Create(const Warehouse& warehouse, const TrafficOptions& options);

  // Advances every vehicle by dt_s, yielding to the AGV footprints given (at their current poses) and to the
  // other vehicles in the same way, so that two never drive into each other. Two that block each other (head
  // on) both stand until reverse_after_s turns them round. Of two whose footprints already overlap (possible only
  // when a route had no clear place at the start), the one with the higher id waits and the other drives out.
  void Step(double time_s, double dt_s, absl::Span<const Footprint> agvs);

  std::vector<VehicleState> States() const;
  void AppendPrimitives(std::vector<ScenePrimitive>* out) const;
  std::vector<Footprint> Footprints() const;

 private:
  struct Vehicle {
    VehicleScript script;
    RoutePath path;
    double s_m = 0.0;
    double direction = 1.0;  // +1 along the route, -1 reversed
    double held_s = 0.0;
    double speed_mps = 0.0;
    double yaw_rate_radps = 0.0;
    Pose2 pose;
  };
  Traffic() = default;
  static Pose2 PoseOnPath(const Vehicle& v, double s_m);
  // The script's speed at `time_s`, before yielding.
  static double ProfileSpeed(const VehicleScript& script, double time_s);
  // True when one of `obstacles` overlaps one of the vehicle's footprints along its route from arc length s_m
  // to distance_m further on (in its direction of travel): the space it is about to sweep, turns included.
  static bool ObstacleAhead(const Vehicle& v, double s_m, double distance_m, absl::Span<const Footprint> obstacles);
  static Footprint FootprintOf(const Vehicle& v);

  TrafficOptions options_;
  std::vector<Vehicle> vehicles_;
};

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_VEHICLES_H_
