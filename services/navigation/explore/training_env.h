#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_TRAINING_ENV_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_TRAINING_ENV_H_

// The fast 2D training environment of the exploration policy (papers/multimodal_agv_warehouse_inventory.txt,
// III.C): randomly generated warehouses on an occupancy grid, the shared bicycle kinematics
// (common/kinematics/bicycle_model.h), and the ego image (services/navigation/ego_image.h) drawn straight from
// the grid, without ray casting:
//   - obstacles: every occupied grid cell inside the image (walls, rack footprints, clutter);
//   - explore areas: the unresolved "uncertain areas", discs placed in front of rack faces;
//   - trajectory: the polyline through the last positions of the vehicle.
// Coverage: each rack face (the long sides of the racks that face free space) is cut into segments; a
// segment is seen when the front camera has it inside its field of view and range with line of sight on
// the grid. Reward per control step: new segments seen, a bonus per uncertain area reached (it is then
// resolved), a penalty for a near miss, a larger penalty for a collision (which ends the episode), and a
// small time cost.
//
// Units: metres, seconds, radians; the world frame has x along the rack rows, y across them, z up.
// Threading: an environment is single-threaded; use one instance per thread.

#include <cstdint>
#include <deque>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/explore/disc_footprint.h"
#include "services/navigation/ego_image.h"
#include "services/navigation/exploration_policy.h"

namespace rackscan::navigation {

// Warehouse seeds below this are kept for evaluation: training (ppo_trainer.h) only uses seeds >= this.
inline constexpr uint64_t kFirstTrainingWarehouseSeed = 1000;

// The ranges the warehouse generator draws from (uniformly), in metres unless stated.
struct WarehouseGenOptions {
  double cell_size_m = 0.25;  // occupancy grid resolution
  int min_rack_rows = 2;
  int max_rack_rows = 4;
  int min_bays_per_row = 2;
  int max_bays_per_row = 5;
  double bay_width_m = 2.7;  // as the simulator's racks (services/simulator/world.h)
  double min_rack_depth_m = 1.0;
  double max_rack_depth_m = 1.2;
  double min_aisle_width_m = 2.8;
  double max_aisle_width_m = 4.0;
  double min_cross_aisle_m = 3.0;  // free space between rack ends and the end walls
  double max_cross_aisle_m = 5.0;
  double min_side_lane_m = 2.5;  // free space between the outer rack rows and the side walls
  double max_side_lane_m = 3.5;
  double wall_thickness_m = 0.5;
  int min_obstacles = 1;  // clutter boxes in the cross aisles and side lanes
  int max_obstacles = 4;
  double min_obstacle_size_m = 0.4;
  double max_obstacle_size_m = 0.9;
  int min_uncertain_areas = 2;
  int max_uncertain_areas = 5;
  double uncertain_area_radius_m = 0.6;
  double uncertain_area_offset_m = 1.0;  // distance of an area's centre from its rack face
  double face_segment_m = 0.5;           // length of one coverage unit of a rack face
};

// A rack face segment: the coverage unit.
struct FaceSegment {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();   // on the face, world frame
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();  // unit, pointing out of the rack into free space
};

struct UncertainArea {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
};

// A generated warehouse: the occupancy grid (row-major, cell (ix, iy) covers
// [origin + ix * cell, origin + (ix + 1) * cell) in x and likewise in y), rack face segments and uncertain
// areas.
struct Warehouse2d {
  uint64_t seed = 0;
  double cell_size_m = 0.25;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  int width_cells = 0;   // along x
  int height_cells = 0;  // along y
  std::vector<uint8_t> occupied;  // 1 = obstacle
  // Distance from each cell centre to the nearest obstacle cell centre, metres.
  std::vector<float> clearance_m;
  std::vector<FaceSegment> faces;
  std::vector<UncertainArea> uncertain_areas;
  int rack_rows = 0;

  bool InGrid(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < width_cells && iy < height_cells; }
  // Cell of a world point; false outside the grid.
  bool CellOf(const Eigen::Vector2d& world, int* ix, int* iy) const;
  // Occupied, or outside the grid.
  bool IsOccupied(const Eigen::Vector2d& world) const;
  // Clearance at a world point (0 outside the grid), metres.
  double ClearanceAt(const Eigen::Vector2d& world) const;
  // True when no occupied cell lies on the grid line between a and b (both ends included).
  bool LineOfSight(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
};

// Generates a warehouse from a seed; the same seed always gives the same warehouse. INVALID_ARGUMENT for
// options out of range (non-positive sizes, min > max, counts < 1).
absl::StatusOr<Warehouse2d> GenerateWarehouse2d(uint64_t seed, const WarehouseGenOptions& options);

struct TrainingEnvOptions {
  WarehouseGenOptions warehouse;
  EgoImageOptions ego;
  kinematics::BicycleModelParams kinematics;
  double control_step_s = kPolicyDecisionPeriodS;  // one action is held this long
  int max_episode_steps = 400;      // then the episode is truncated (200 s at the default step)
  int trajectory_length = 240;      // positions kept for the trajectory channel (one per step)
  // Vehicle footprint: discs along the x axis of base_link (the reference point).
  DiscFootprint footprint;
  double near_miss_margin_m = 0.35;  // a footprint disc this close to an obstacle is a near miss
  // Front camera: mounted at camera_x_m on the vehicle axis, looking forwards.
  double camera_x_m = 1.0;
  double camera_fov_rad = M_PI / 2.0;
  double camera_range_m = 4.5;
  double camera_min_incidence_cos = 0.25;  // faces seen at grazing angles beyond this do not count
  double reach_radius_m = 1.0;       // the reference point this close to an area's centre resolves it
  double start_clearance_m = 1.2;    // clearance of the random start position
  // Reward terms.
  double reward_per_face_segment = 0.2;
  double reward_uncertain_area = 3.0;
  double reward_collision = -10.0;
  double reward_near_miss = -0.1;
  double reward_per_step = -0.01;
};

struct StepResult {
  double reward = 0.0;
  bool done = false;       // the episode ended: collision, truncation, or every face seen
  bool collision = false;
  bool near_miss = false;
  int new_faces = 0;
  int resolved = 0;        // uncertain areas resolved in this step
};

// How many times finer the obstacle bounds image (TrainingEnv::ObserveObstacleBounds) is than the ego image.
inline constexpr int kObstacleBoundsUpsampling = 2;
// The obstacle bounds image's geometry: the ego image's area at kObstacleBoundsUpsampling x its resolution.
EgoImageOptions ObstacleBoundsImageOptions(const EgoImageOptions& ego);

class TrainingEnv {
 public:
  // INVALID_ARGUMENT for bad options (bad kinematics, non-positive step, steps or radii).
  static absl::StatusOr<TrainingEnv> Create(const TrainingEnvOptions& options);

  // Starts an episode in the warehouse of `warehouse_seed` at a random collision-free pose drawn with a
  // generator seeded from the same seed: the same seed always gives the same episode.
  absl::Status Reset(uint64_t warehouse_seed);
  // Applies a discrete action for one control step. INVALID_ARGUMENT for an index outside [0, 15) or when
  // no episode is running (before Reset, or after done).
  absl::StatusOr<StepResult> Step(int action_index);

  // The ego image at the current pose, as the policy was trained on it: a pixel is an obstacle when the cell
  // under its centre is occupied. At angles between the grid's and the image's axes this can miss an occupied
  // cell altogether (the pixel centres step over it), so it is no bound on where obstacles are.
  EgoImage Observe() const;
  // An image at the current pose whose obstacle channel is a bound for a safety check, at
  // kObstacleBoundsUpsampling x the ego image's resolution: a pixel is an obstacle when any of its centre, edge
  // midpoints and corners lies in an occupied cell. Those points lie half a pixel apart, closer than a cell's
  // side divided by sqrt(2) (Create refuses smaller cells), so at no angle can they all miss a cell: every
  // occupied cell in the image's area is marked in a pixel it overlaps (the marks reach up to a pixel past it).
  // The other channels are empty. The action shield checks against it; action_shield_test measures how much
  // more room it can show than InCollision allows.
  EgoImage ObserveObstacleBounds() const;
  // Writes the ego image (C, H, W floats) into `out`, which must hold 3 * size * size floats.
  void ObserveInto(float* out) const;

  const Warehouse2d& warehouse() const { return warehouse_; }
  const Pose2& pose() const { return pose_; }
  double speed_mps() const { return speed_mps_; }
  int steps() const { return steps_; }
  double elapsed_s() const { return steps_ * options_.control_step_s; }
  bool running() const { return running_; }
  // Fraction of face segments seen so far, in [0, 1].
  double coverage() const;
  int faces_seen() const { return faces_seen_; }
  int uncertain_resolved() const { return resolved_; }
  int collisions() const { return collisions_; }
  double episode_reward() const { return episode_reward_; }
  const TrainingEnvOptions& options() const { return options_; }

  // True when any footprint disc at `pose` overlaps an obstacle.
  bool InCollision(const Pose2& pose) const;
  // The smallest clearance of the footprint discs minus their radius (negative in collision), metres.
  double FootprintMargin(const Pose2& pose) const;

 private:
  TrainingEnv(const TrainingEnvOptions& options, const kinematics::BicycleModel& model)
      : options_(options), model_(model) {}
  // Marks the face segments the camera sees at the current pose; returns how many are new.
  int UpdateSeenFaces();
  int UpdateResolvedAreas();

  TrainingEnvOptions options_;
  kinematics::BicycleModel model_;
  Warehouse2d warehouse_;
  std::vector<uint8_t> seen_;
  std::vector<uint8_t> resolved_flags_;
  std::deque<Eigen::Vector2d> trajectory_;
  Pose2 pose_;
  double speed_mps_ = 0.0;
  int steps_ = 0;
  int faces_seen_ = 0;
  int resolved_ = 0;
  int collisions_ = 0;
  double episode_reward_ = 0.0;
  bool running_ = false;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_TRAINING_ENV_H_
