#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_FRONTIER_POLICY_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_FRONTIER_POLICY_H_

// The classical exploration baseline (the "frontier" backend of exploration_policy.h, and the fallback when no
// rl policy file is present). Per call:
//   1. Mapping: a world-frame occupancy grid accumulated from the ego images. Obstacle pixels are occupied;
//      cells along rays from the vehicle up to the first obstacle pixel (and at most free_range_m) are free;
//      everything else stays unknown. Occupied is sticky (the warehouse is static).
//   2. Goal: the closest frontier (a free cell next to an unknown cell) by path length, or an explore-area
//      pixel of the current ego image when one is closer, found by Dijkstra from the vehicle cell over free
//      cells with at least inflation_radius_m of clearance from occupied cells; a soft cost keeps paths away
//      from obstacles.
//   3. Following: pure pursuit towards the path point lookahead_m ahead, realised as the forward action of the
//      nearest curvature (the fast one on long straight paths), or a reversing turn when the point is behind.
//      The choice is rolled out with the bicycle model over horizon_s; if the footprint would come closer than
//      safety_margin_m to a known obstacle, the safe action whose rollout ends closest to the pursuit point is
//      taken instead (backward actions cost extra).
// A goal the vehicle does not get closer to for stuck_steps steps is given up (goals within blacklist_radius_m
// of it are skipped from then on); so is the current goal when the vehicle stays within stagnation_radius_m
// for stagnation_steps steps (an oscillating manoeuvre). With no reachable goal left it keeps moving along the safest action.
//
// Threading: one instance per vehicle; calls serialized by the caller.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/exploration_policy.h"
#include "services/navigation/explore/disc_footprint.h"

namespace rackscan::navigation {

struct FrontierPolicyOptions {
  EgoImageOptions ego;                 // must match the images passed to ChooseAction
  kinematics::BicycleModelParams kinematics;
  double cell_size_m = 0.25;           // occupancy grid resolution
  double map_size_m = 160.0;           // the grid is map_size_m square, centred on the first pose
  // Free space is marked only this far from the vehicle, so that frontiers lead the vehicle close enough to
  // the rack faces for the front camera (about its range).
  double free_range_m = 4.5;
  int rays = 360;                      // rays per update over 360 degrees
  double planning_window_m = 48.0;     // Dijkstra runs in this square around the vehicle
  double inflation_radius_m = 1.0;     // cells with less clearance are not traversable
  double soft_clearance_m = 1.5;       // below this clearance a cell costs extra
  double soft_clearance_cost = 4.0;    // extra cost per cell at zero clearance, scaled linearly
  double escape_radius_m = 1.0;        // cells this close to the vehicle are traversable regardless
  double min_goal_distance_m = 3.0;    // frontier cells closer than this (straight line) are not goals
  double lookahead_m = 2.5;            // pure pursuit lookahead along the path
  double horizon_s = 2.0;              // action rollout horizon
  double control_step_s = 0.5;         // nominal hold time of one action
  double backward_cost_m = 0.6;        // added to the fallback score of backward actions
  double reverse_enter_angle_rad = 1.2;   // a pursuit point further off the heading starts a reversing turn
  double reverse_exit_angle_rad = 0.35;   // ... which ends once the point is within this angle
  int stuck_steps = 20;                // a goal not approached by progress_m in this many steps is given up
  double progress_m = 0.5;
  double blacklist_radius_m = 1.5;     // goals this close to a given-up goal are skipped
  // A vehicle that stays within stagnation_radius_m for stagnation_steps steps gives up its current goal.
  int stagnation_steps = 30;
  double stagnation_radius_m = 1.0;
  int fallback_hold_steps = 4;         // a fallback action is held this many further steps while safe
  double fast_min_path_m = 3.0;        // the fast action needs this much straight path left
  double fast_clearance_m = 1.5;       // the fast action needs this much footprint margin
  // The footprint used for the safety check of rollouts (discs along base_link x), as the environment's.
  DiscFootprint footprint;
  double safety_margin_m = 0.1;        // extra clearance a rollout needs
};

// INVALID_ARGUMENT for bad options.
absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateFrontierPolicy(const FrontierPolicyOptions& options);

// Uniform random actions from a generator seeded with `seed` (the "random" backend).
std::unique_ptr<ExplorationPolicy> CreateRandomPolicy(uint64_t seed);

// The checks every backend applies to its input: an ego image of the configured size and finite pose and
// speed. INVALID_ARGUMENT with a message otherwise.
absl::Status ValidateExplorationInput(const ExplorationInput& input, const EgoImageOptions& expected);

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_FRONTIER_POLICY_H_
