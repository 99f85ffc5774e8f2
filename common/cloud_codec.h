#ifndef RACKSCAN_COMMON_CLOUD_CODEC_H_
#define RACKSCAN_COMMON_CLOUD_CODEC_H_

// Packs rackscan::PointCloud into rackscan.v1.PointCloud (little-endian float32 per sensor.proto) and back.
// Decoding rejects malformed input with INVALID_ARGUMENT and a message that says what is wrong.

#include <cstdint>

#include "absl/status/statusor.h"
#include "common/point_cloud.h"
#include "rackscan/v1/sensor.pb.h"

namespace rackscan {

struct CloudLimits {
  // Most points accepted in one cloud; 2 x 64 x 1024 lidar columns fit four times over.
  uint32_t max_points = 524288;
  // Points farther than this from the frame origin are rejected as absurd, metres.
  float max_abs_coordinate_m = 1000.0f;
};

// Encodes with XYZI, XYZIR (when rings are present) or XYZI_ID (when object ids are present; ids win).
// INVALID_ARGUMENT when rings or object_ids are non-empty but not one per point.
absl::StatusOr<v1::PointCloud> EncodeCloud(const PointCloud& cloud);

// Decodes and validates: a known layout, byte length = point_count x stride, point_count within limits,
// every coordinate and intensity finite, coordinates within limits. An empty cloud is valid.
absl::StatusOr<PointCloud> DecodeCloud(const v1::PointCloud& message, const CloudLimits& limits = CloudLimits());

// The same checks as DecodeCloud without building a PointCloud: reads the packed floats in place (no
// allocation), for ingress paths that forward the message untouched.
absl::Status ValidateCloud(const v1::PointCloud& message, const CloudLimits& limits = CloudLimits());

// Bytes per point of a layout, 0 for UNSPECIFIED or unknown values.
uint32_t PointStrideBytes(v1::PointLayout layout);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_CLOUD_CODEC_H_
