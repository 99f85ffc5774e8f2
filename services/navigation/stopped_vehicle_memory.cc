#include "services/navigation/stopped_vehicle_memory.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

// Whether one of `vehicles` can be the vehicle at `position` tracked on: within distance_m and no faster than
// max_speed_mps. A vehicle that stands, or has just started again, cannot be fast; one passing by at speed is
// another vehicle, and must neither release a held vehicle nor keep a lost one from being held.
bool AnyRematch(const std::vector<DynamicVehicleEstimate>& vehicles, const Eigen::Vector2d& position,
                double distance_m, double max_speed_mps) {
  return std::any_of(vehicles.begin(), vehicles.end(), [&](const DynamicVehicleEstimate& v) {
    return (v.position_world - position).norm() <= distance_m && v.velocity_world.norm() <= max_speed_mps;
  });
}

}  // namespace

absl::Status ValidateStoppedVehicleMemoryOptions(const StoppedVehicleMemoryOptions& options) {
  for (const auto& [name, value] : {std::pair<const char*, double>{"rematch_distance_m", options.rematch_distance_m},
                                    {"max_stopping_speed_mps", options.max_stopping_speed_mps},
                                    {"hold_s", options.hold_s}}) {
    if (!std::isfinite(value) || value <= 0.0) {
      return absl::InvalidArgumentError(absl::StrCat("stopped vehicle memory: ", name, " must be > 0, got ", value));
    }
  }
  return absl::OkStatus();
}

StoppedVehicleMemory::StoppedVehicleMemory(const StoppedVehicleMemoryOptions& options) : options_(options) {}

std::vector<DynamicVehicleEstimate> StoppedVehicleMemory::Update(const std::vector<DynamicVehicleEstimate>& reported,
                                                                 double now_s) {
  const double distance_m = options_.rematch_distance_m;
  for (const DynamicVehicleEstimate& lost : previous_) {
    if (lost.velocity_world.norm() > options_.max_stopping_speed_mps ||
        AnyRematch(reported, lost.position_world, distance_m, options_.max_stopping_speed_mps)) {
      continue;
    }
    ReleaseIf([&](const HeldVehicle& h) {
      return (h.vehicle.position_world - lost.position_world).norm() <= distance_m;
    });
    HeldVehicle h{lost, previous_s_};
    h.vehicle.velocity_world = Eigen::Vector2d::Zero();
    h.vehicle.held = true;
    held_.push_back(h);
  }
  ReleaseIf([&](const HeldVehicle& h) {
    return now_s - h.last_reported_s > options_.hold_s ||
           AnyRematch(reported, h.vehicle.position_world, distance_m, options_.max_stopping_speed_mps);
  });
  previous_ = reported;
  previous_s_ = now_s;
  std::vector<DynamicVehicleEstimate> out = reported;
  for (const HeldVehicle& h : held_) out.push_back(h.vehicle);
  return out;
}

}  // namespace rackscan::navigation
