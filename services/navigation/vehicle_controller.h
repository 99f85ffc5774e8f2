#ifndef RACKSCAN_SERVICES_NAVIGATION_VEHICLE_CONTROLLER_H_
#define RACKSCAN_SERVICES_NAVIGATION_VEHICLE_CONTROLLER_H_

// One vehicle's navigation state machine, without gRPC. Modes:
//   IDLE     the vehicle holds still;
//   MANUAL   it runs the actions of the latest operator move, then holds still; an action the safety monitor
//            stops or stale sensing holds up stays queued, for up to max_move_hold_s, so a move that waited for
//            a crossing vehicle then goes on (a step the monitor only slows counts as done);
//   EXPLORE  the exploration policy chooses an action every control cycle from the ego image, among the actions
//            the safety monitor lets through when there are any;
//   STOPPED  it holds still until a new mode or move is given.
// Stop() wins: the very next Tick() returns a stop whatever the mode, even when a move or mode arrives between
// the Stop() and that Tick(), and the safety monitor has the last word on every other action. Thread-safe: updates, commands and Tick() may come from different threads.

#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "services/navigation/ego_image.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/move_planner.h"
#include "services/navigation/obstacle_memory.h"
#include "services/navigation/safety_monitor.h"
#include "services/navigation/stopped_vehicle_memory.h"

namespace rackscan::navigation {

enum class Mode { kIdle, kManual, kExplore, kStopped };
const char* ModeName(Mode mode);

struct ControlOutput {
  int action = -1;  // -1 = stop
  double speed_mps = 0.0;
  double steering_rad = 0.0;
  Mode mode = Mode::kIdle;
  std::string safety_reason;  // why the action was slowed or stopped by safety
};

struct VehicleControllerOptions {
  EgoImageOptions ego;
  // Past positions kept for the trajectory channel, and the spacing between them, metres.
  int trajectory_length = 400;
  double trajectory_spacing_m = 0.25;
  // Sensing older than this (seconds of the Tick clock) is not trusted: explore and manual moves stop.
  double sensing_timeout_s = 1.0;
  // true: the ego image and the safety check see the remembered obstacles (obstacle_memory.h), which keep
  // what is too low for the lidars to see near the vehicle; false: the latest scan only.
  bool remember_obstacles = true;
  // The memory's height band is the ego image's (ego.obstacle_min_height_m .. obstacle_max_height_m).
  ObstacleMemoryOptions obstacle_memory;
  // In EXPLORE the policy's action is held this long before the policy chooses again (the period it was
  // trained at), unless the safety monitor stops it first: then the policy chooses again at once. The safety
  // check itself runs every Tick.
  double policy_decision_period_s = kPolicyDecisionPeriodS;
  // Vehicles that vehicle detection stopped reporting are kept where they stopped, for the safety check.
  StoppedVehicleMemoryOptions stopped_vehicles;
  // Vehicle detection reports every scan (10 Hz), with or without vehicles. A list older than this (seconds of
  // the Tick clock: the stream failed or hangs) no longer stands for where vehicles are; it is dropped as if
  // an empty report had come, so the stopped-vehicle memory keeps only the slow ones.
  double vehicle_report_timeout_s = 1.0;
  // A manual move held up (stopped, not slowed) for longer than this is given up, so that it does not start
  // by surprise when the way clears much later.
  double max_move_hold_s = 10.0;
};

// The obstacle options the controller works with: options.obstacle_memory in the ego image's height band. Also
// what the obstacle points given to UpdateSensing should be thinned with.
ObstacleMemoryOptions ObstacleOptionsFor(const VehicleControllerOptions& options);

// INVALID_ARGUMENT naming the field for invalid obstacle memory or stopped vehicle options.
absl::Status ValidateVehicleControllerOptions(const VehicleControllerOptions& options);

class VehicleController {
 public:
  VehicleController(std::string vehicle_id, VehicleControllerOptions options, const MovePlanner* planner,
                    const SafetyMonitor* safety, std::unique_ptr<ExplorationPolicy> policy);

  const std::string& vehicle_id() const { return vehicle_id_; }

  // IDLE, MANUAL, EXPLORE or STOPPED. Entering EXPLORE resets the policy; leaving MANUAL drops queued moves.
  void SetMode(Mode mode);
  // Replaces any queued move with this one and enters MANUAL; returns the planned actions. INVALID_ARGUMENT for
  // a bad distance.
  absl::StatusOr<std::vector<int>> Move(const MoveRequestSpec& request);
  // Enters STOPPED and drops queued moves; the next Tick() stops, whatever comes before it.
  void Stop(const std::string& source);

  // Latest localization and lidar obstacle points (base_link, e.g. ThinObstaclePoints), at `now_s` on the Tick
  // clock. With remember_obstacles they are folded into the obstacle memory.
  void UpdateSensing(const Pose2& world_from_vehicle, std::vector<Eigen::Vector3f> obstacles_vehicle, double speed_mps,
                     double now_s);
  // The moving vehicles that vehicle detection reports now, at `now_s` on the Tick clock. The safety check
  // sees them and, for a while, those it reported before and no longer does (stopped_vehicle_memory.h).
  void UpdateDynamicVehicles(const std::vector<DynamicVehicleEstimate>& vehicles, double now_s);
  // Uncertain areas from inventory mapping (world frame), drawn into the explore channel.
  void UpdateExploreAreas(std::vector<Cuboid> areas);

  // One control cycle at `now_s` (monotonic seconds).
  ControlOutput Tick(double now_s);

  Mode mode() const;
  Pose2 pose() const;
  // How many uncertain areas UpdateExploreAreas last gave.
  size_t explore_area_count() const;
  // How many dynamic vehicles the safety check now uses (reported and held).
  size_t dynamic_vehicle_count() const;
  ControlOutput last_output() const;
  std::string stop_source() const;

  // The ego image at the current pose from the current inputs (also what EXPLORE feeds the policy).
  EgoImage BuildEgoImage() const;

 private:
  EgoImage BuildEgoImageLocked() const;

  const std::string vehicle_id_;
  const VehicleControllerOptions options_;
  const MovePlanner* planner_;
  const SafetyMonitor* safety_;
  mutable std::mutex mutex_;
  std::unique_ptr<ExplorationPolicy> policy_;
  Mode mode_ = Mode::kIdle;
  std::deque<int> queued_actions_;
  // EXPLORE: the policy's last choice and when it was made (-1: none, choose at the next Tick).
  int explore_action_ = -1;
  double explore_action_stamp_s_ = 0.0;
  std::string stop_source_;
  // The source of a Stop() that no Tick() has answered yet: that Tick() stops, even if a move or mode came in
  // between.
  std::optional<std::string> pending_stop_source_;
  Pose2 pose_;
  bool have_pose_ = false;
  double speed_mps_ = 0.0;
  double sensing_stamp_s_ = -1e9;
  ObstacleMemory obstacle_memory_;
  // What the ego image and the safety check see: the memory's cells or the latest scan, in base_link.
  std::vector<Eigen::Vector3f> obstacles_vehicle_;
  StoppedVehicleMemory stopped_vehicles_;
  // Reported and held vehicles, what the safety check sees.
  std::vector<DynamicVehicleEstimate> vehicles_;
  double vehicles_stamp_s_ = 0.0;    // when vehicles_ was last updated, Tick clock
  double move_held_since_s_ = -1.0;  // MANUAL: since when the queue's first action has been held up (-1: not)
  std::vector<Cuboid> explore_areas_;
  std::deque<Eigen::Vector2d> trajectory_;
  ControlOutput last_output_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_VEHICLE_CONTROLLER_H_
