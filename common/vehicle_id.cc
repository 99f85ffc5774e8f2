#include "common/vehicle_id.h"

#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

constexpr size_t kMaxVehicleIdLength = 63;
// Longer ids are cut in messages, so that a message stays far below gRPC's 8 KiB of status metadata.
constexpr size_t kMaxQuotedIdLength = 80;

}  // namespace

bool IsValidVehicleId(absl::string_view vehicle_id) {
  if (vehicle_id.empty() || vehicle_id.size() > kMaxVehicleIdLength || vehicle_id[0] == '-') return false;
  for (char c : vehicle_id) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-')) return false;
  }
  return true;
}

std::string InvalidVehicleIdMessage(absl::string_view vehicle_id) {
  const std::string quoted = vehicle_id.size() <= kMaxQuotedIdLength
                                 ? std::string(vehicle_id)
                                 : absl::StrCat(vehicle_id.substr(0, kMaxQuotedIdLength), "... (", vehicle_id.size(),
                                                " characters)");
  return absl::StrCat("vehicle id '", quoted, "' must be 1..63 lowercase letters, digits or '-', not starting with '-'");
}

}  // namespace rackscan
