#ifndef RACKSCAN_SERVICES_NAVIGATION_EXPLORE_ACTION_SHIELD_H_
#define RACKSCAN_SERVICES_NAVIGATION_EXPLORE_ACTION_SHIELD_H_

// A safety shield for a learned exploration policy: which of the 15 discrete actions can be held for one
// control step without the footprint coming close to an obstacle pixel of the ego image. A learned policy
// collides now and then (the penalty only makes it rare), so the rl backend samples only among the actions
// the shield allows.
//
// The arc of each action (the shared bicycle model, from the image's vehicle pose) is checked at `substeps`
// points against a clearance field of the obstacle channel (Euclidean distance transform between pixel
// centres, interpolated bilinearly). Because the model
// has no inertia and a backward action with the same steering retraces a forward arc exactly (and the other
// way round), a step that keeps clear always leaves a way back out: checking one step ahead is enough in a
// static scene. Obstacles outside the image are unknown and count as clear.
//
// Threading: const methods are safe to call concurrently.

#include <array>

#include "absl/status/statusor.h"
#include "common/kinematics/bicycle_model.h"
#include "services/navigation/ego_image.h"
#include "services/navigation/explore/disc_footprint.h"

namespace rackscan::navigation {

struct ActionShieldOptions {
  kinematics::BicycleModelParams kinematics;
  DiscFootprint footprint;
  double step_duration_s = 0.5;  // how long an action is held (the control step)
  int substeps = 4;              // collision checks along the arc of one step
  // Clearance the footprint must keep, metres. It covers the quantisation of obstacles to ego pixels (half a
  // pixel diagonal is 0.18 m at 0.25 m per pixel).
  double safety_margin_m = 0.15;
  // When no action qualifies, the actions with at most this much less room than the roomiest are allowed, so
  // that the policy still has a choice (with the roomiest alone, two poses whose roomiest actions lead to
  // each other hold the vehicle between them for good).
  double roomiest_tolerance_m = 0.02;
};

// What the shield says about one ego image.
struct ShieldVerdict {
  // Per action, the smallest footprint margin (clearance minus disc radius, metres) along its arc over one
  // step; +inf when no obstacle pixel is near.
  std::array<double, kinematics::kNumDiscreteActions> margins_m{};
  double current_margin_m = 0.0;  // the footprint's margin at the image's vehicle pose
  // The actions that keep safety_margin_m, or, when the vehicle is already closer than that, those that gain
  // room. When none qualifies, those within roomiest_tolerance_m of the largest margin.
  std::array<bool, kinematics::kNumDiscreteActions> allowed{};
};

class ActionShield {
 public:
  // INVALID_ARGUMENT for bad options (kinematics, footprint, non-positive times or counts, negative margin or
  // tolerance).
  static absl::StatusOr<ActionShield> Create(const ActionShieldOptions& options);

  ShieldVerdict Check(const EgoImage& ego) const;

 private:
  ActionShield(const ActionShieldOptions& options, const kinematics::BicycleModel& model)
      : options_(options), model_(model) {}

  ActionShieldOptions options_;
  kinematics::BicycleModel model_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_EXPLORE_ACTION_SHIELD_H_
