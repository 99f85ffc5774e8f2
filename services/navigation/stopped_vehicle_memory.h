#ifndef RACKSCAN_SERVICES_NAVIGATION_STOPPED_VEHICLE_MEMORY_H_
#define RACKSCAN_SERVICES_NAVIGATION_STOPPED_VEHICLE_MEMORY_H_

// Vehicles that came to a halt, kept for the safety check. Vehicle detection reports moving vehicles only, so
// a forklift that stops to let the AGV pass leaves its output about a second later, and then only its lidar
// points stand for it. Near the AGV they do not show where it is: the lidars (2.05 m high, beams down to
// -22.5 degrees) miss a tugger's 0.8 m high body within about 3 m, and no lidar sees a forklift's forks, which
// lie 0.05-0.1 m above the floor, under the obstacle height band. In the 3D evaluation with the detector in
// the loop (2026-12-22) every run of contacts with traffic began with the AGV driving into such a vehicle
// standing still, which the detector had in most cases last reported 4.5-11 s before, within 0.9 m of where
// it stood (explore/README.md, "Vehicles that stopped").
//
// Rule, per update with the vehicles reported now:
// - a vehicle of the previous update that none reported now lies within rematch_distance_m of, and whose
//   speed was at most max_stopping_speed_mps, is held: kept where it was last reported, with zero velocity;
//   of two such lost within rematch_distance_m of each other (two tracks of one vehicle) the later is held;
// - a held vehicle is released when a reported vehicle no faster than max_stopping_speed_mps lies within
//   rematch_distance_m of it (it is tracked again; a vehicle that has just started again is slow, one passing
//   at speed is another vehicle) or hold_s after it was last reported. The same test decides whether a lost
//   vehicle is still reported. Until 2026-12-25 any vehicle within the distance counted, and a forklift
//   passing a standing one released it (found in review).
// Vehicles lost at a higher speed drove on out of sight and are not held.
//
// Units: metres, seconds, m/s; positions in the world frame. Thread-compatible.

#include <algorithm>
#include <vector>

#include "absl/status/status.h"
#include "services/navigation/safety_monitor.h"

namespace rackscan::navigation {

struct StoppedVehicleMemoryOptions {
  // Farther than the detector's position error near the AGV (up to about 1.2 m, where only part of a vehicle
  // is seen), nearer than two vehicles queueing nose to tail.
  double rematch_distance_m = 2.0;
  // A braking vehicle's track lags its speed: the last reports before a stop measured 0.44-0.69 m/s.
  double max_stopping_speed_mps = 1.0;
  // Longer than the simulator's traffic stands before it turns round (10 s, TrafficOptions::reverse_after_s).
  double hold_s = 20.0;
};

// INVALID_ARGUMENT naming the field for a non-positive or non-finite value.
absl::Status ValidateStoppedVehicleMemoryOptions(const StoppedVehicleMemoryOptions& options);

class StoppedVehicleMemory {
 public:
  // The options must be valid (ValidateStoppedVehicleMemoryOptions).
  explicit StoppedVehicleMemory(const StoppedVehicleMemoryOptions& options);

  // Folds in the vehicles reported at now_s (seconds, non-decreasing) by the rule above; returns them followed
  // by the vehicles held, which have `held` set and zero velocity.
  std::vector<DynamicVehicleEstimate> Update(const std::vector<DynamicVehicleEstimate>& reported, double now_s);

  size_t held() const { return held_.size(); }

 private:
  struct HeldVehicle {
    DynamicVehicleEstimate vehicle;
    double last_reported_s = 0.0;
  };

  template <typename Predicate>
  void ReleaseIf(Predicate predicate) {
    held_.erase(std::remove_if(held_.begin(), held_.end(), predicate), held_.end());
  }

  StoppedVehicleMemoryOptions options_;
  std::vector<DynamicVehicleEstimate> previous_;
  double previous_s_ = 0.0;
  std::vector<HeldVehicle> held_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_STOPPED_VEHICLE_MEMORY_H_
