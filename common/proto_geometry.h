#ifndef RACKSCAN_COMMON_PROTO_GEOMETRY_H_
#define RACKSCAN_COMMON_PROTO_GEOMETRY_H_

// Conversions between common/geometry.h and the rackscan.v1 geometry messages. FromProto functions validate:
// finite values and a rotation quaternion of unit length (within 1e-3), else INVALID_ARGUMENT.

#include <string>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "rackscan/v1/geometry.pb.h"

namespace rackscan {

v1::Pose3 ToProto(const Rigid3& transform, const std::string& parent_frame, const std::string& child_frame);
absl::StatusOr<Rigid3> FromProto(const v1::Pose3& pose);

v1::Pose2 ToProto(const Pose2& pose, const std::string& frame);
absl::StatusOr<Pose2> FromProto(const v1::Pose2& pose);

v1::Cuboid ToProto(const Cuboid& cuboid, const std::string& frame);
absl::StatusOr<Cuboid> FromProto(const v1::Cuboid& cuboid);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_PROTO_GEOMETRY_H_
