#ifndef RACKSCAN_SERVICES_NAVIGATION_SIM_EXPLORATION_H_
#define RACKSCAN_SERVICES_NAVIGATION_SIM_EXPLORATION_H_

// One exploration run in the 3D simulator (services/simulator), as the deployed system drives: the lidar
// rig's cloud, thinned as the navigation service thins it, feeds the same VehicleController (ego image from
// the lidar, obstacle memory, exploration policy, action shield, safety monitor) at 10 Hz, and the simulated
// AGV follows its actions. Coverage is the inventory service's measure (rack_face_coverage.h: rack faces
// inside the front camera's view within 5 m), taken from the camera pose every control cycle.
// What the 2D environment (explore/exploration_runner.h) leaves out is all here: lidar occlusion, the
// lidars' blind zone near the vehicle, the 3D warehouse's pallet rows, columns and clutter, scripted traffic.
// Uncertain areas are not fed (no inventory mapping in the loop). Dynamic vehicles reach the safety check as
// lidar points, and also as tracked vehicles with velocities: with dynamic_vehicles = kDetector from the
// vehicle detection library (services/vehicle_detection, the warehouse forklift preset with the racks as
// keep-out zones, as the demo runs the service) on the AGV's own scans; with kTruth from the simulator's true
// poses and velocities (a perfect vehicle detection, to separate its errors from navigation's).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/exploration_runner.h"
#include "services/navigation/move_planner.h"
#include "services/navigation/obstacle_memory.h"
#include "services/navigation/safety_monitor.h"
#include "services/navigation/vehicle_controller.h"
#include "services/simulator/simulator.h"
#include "services/simulator/world.h"
#include "services/vehicle_detection/vehicle_detector.h"

namespace rackscan::navigation {

enum class DynamicVehicleSource { kNone, kDetector, kTruth };

struct SimNavigatorOptions {
  double control_period_s = 0.1;  // the navigation service's 10 Hz
  bool remember_obstacles = true; // VehicleControllerOptions::remember_obstacles
  DynamicVehicleSource dynamic_vehicles = DynamicVehicleSource::kNone;
  // Keep-out zones of the vehicle detector (kDetector): the racks' footprints, world frame.
  std::vector<Cuboid> rack_footprints;
};

// One simulated AGV in EXPLORE mode under the navigation controller, as the service runs it: Feed() hands it
// the AGV's frames (the cloud thinned as the service thins it), Command() ticks the controller at the
// simulator's time and applies the action (a stop is a zero drive command). Not thread-safe.
class SimAgvNavigator {
 public:
  // The policy's error for bad policy options; INVALID_ARGUMENT for a non-positive control period.
  static absl::StatusOr<std::unique_ptr<SimAgvNavigator>> Create(const std::string& agv_id,
                                                                 const ExplorationPolicyOptions& policy_options,
                                                                 const SimNavigatorOptions& options);
  // Frames of other vehicles and frames without a cloud are ignored. The vehicle detector's error for a scan
  // it rejects (the controller has the scan by then).
  absl::Status Feed(const sim::SensorFrame& frame);
  // Uncertain areas from inventory mapping, drawn into the ego image's explore channel.
  void SetExploreAreas(std::vector<Cuboid> areas);
  // The simulator's error for a refused command; returns the action applied (-1 = stop).
  absl::StatusOr<int> Command(sim::Simulator& world);

 private:
  SimAgvNavigator(std::string agv_id, const SimNavigatorOptions& options, kinematics::BicycleModel model,
                  std::unique_ptr<ExplorationPolicy> policy,
                  std::unique_ptr<vehicle_detection::VehicleDetector> vehicle_detector);

  const std::string agv_id_;
  const SimNavigatorOptions options_;
  const MovePlanner planner_;
  const SafetyMonitor safety_;
  const ObstacleMemoryOptions thinning_;
  VehicleController controller_;
  std::unique_ptr<vehicle_detection::VehicleDetector> vehicle_detector_;  // kDetector only
};

struct SimExplorationOptions {
  sim::WarehousePreset warehouse = sim::WarehousePreset::kSmall;
  double minutes = 3.0;           // simulated time budget
  double sample_period_s = 10.0;  // one coverage sample per this many simulated seconds
  SimNavigatorOptions navigator;
};

// Runs the policy from the AGV's start pose in the simulated warehouse of `seed` (world, traffic and sensor
// noise). The result's collisions are the simulator's contacts (a move refused because the AGV would overlap
// something; one per contact, whoever moved into whom); uncertain_* stay 0. INVALID_ARGUMENT for a non-positive budget or period; the simulator's or the policy's
// error otherwise.
absl::StatusOr<ExplorationRunResult> RunSimExploration(const ExplorationPolicyOptions& policy_options, uint64_t seed,
                                                       const SimExplorationOptions& options);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_SIM_EXPLORATION_H_
