#ifndef RACKSCAN_COMMON_VEHICLE_ID_H_
#define RACKSCAN_COMMON_VEHICLE_ID_H_

// The one rule for vehicle ids, everywhere a vehicle is named: sensing admits frames by it, and every other
// service refuses what sensing would never deliver.

#include <string>

#include "absl/strings/string_view.h"

namespace rackscan {

// True for 1..63 characters of lowercase letters, digits and '-', starting with a letter or digit.
bool IsValidVehicleId(absl::string_view vehicle_id);

// "vehicle id 'X' must be ..." for an error message; `vehicle_id` is shortened when long.
std::string InvalidVehicleIdMessage(absl::string_view vehicle_id);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_VEHICLE_ID_H_
