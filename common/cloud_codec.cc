#include "common/cloud_codec.h"

#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

static_assert(sizeof(float) == 4, "packed clouds need 32-bit floats");
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "packed clouds are little-endian; add byte swapping");

constexpr uint32_t kFloatBytes = 4;

}  // namespace

uint32_t PointStrideBytes(v1::PointLayout layout) {
  switch (layout) {
    case v1::POINT_LAYOUT_XYZI:
      return 4 * kFloatBytes;
    case v1::POINT_LAYOUT_XYZIR:
    case v1::POINT_LAYOUT_XYZI_ID:
      return 5 * kFloatBytes;
    default:
      return 0;
  }
}

absl::StatusOr<v1::PointCloud> EncodeCloud(const PointCloud& cloud) {
  const size_t n = cloud.points.size();
  if (!cloud.rings.empty() && cloud.rings.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat("cloud has ", n, " points but ", cloud.rings.size(), " rings"));
  }
  if (!cloud.object_ids.empty() && cloud.object_ids.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("cloud has ", n, " points but ", cloud.object_ids.size(), " object ids"));
  }
  v1::PointLayout layout = v1::POINT_LAYOUT_XYZI;
  const std::vector<int32_t>* extra = nullptr;
  if (!cloud.object_ids.empty()) {
    layout = v1::POINT_LAYOUT_XYZI_ID;
    extra = &cloud.object_ids;
  } else if (!cloud.rings.empty()) {
    layout = v1::POINT_LAYOUT_XYZIR;
    extra = &cloud.rings;
  }
  const uint32_t stride = PointStrideBytes(layout);
  v1::PointCloud message;
  message.set_frame(cloud.frame);
  message.set_layout(layout);
  message.set_point_count(static_cast<uint32_t>(n));
  std::string* data = message.mutable_data();
  data->resize(n * stride);
  char* out = data->data();
  for (size_t i = 0; i < n; ++i) {
    std::memcpy(out, &cloud.points[i], 4 * kFloatBytes);
    if (extra != nullptr) {
      const float value = static_cast<float>((*extra)[i]);
      std::memcpy(out + 4 * kFloatBytes, &value, kFloatBytes);
    }
    out += stride;
  }
  return message;
}

absl::Status ValidateCloud(const v1::PointCloud& message, const CloudLimits& limits) {
  const uint32_t stride = PointStrideBytes(message.layout());
  if (stride == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("cloud layout ", static_cast<int>(message.layout()), " (",
                     v1::PointLayout_IsValid(message.layout()) ? v1::PointLayout_Name(message.layout()) : "unknown",
                     ") is not a point layout: use POINT_LAYOUT_XYZI, POINT_LAYOUT_XYZIR or POINT_LAYOUT_XYZI_ID"));
  }
  const uint64_t n = message.point_count();
  if (n > limits.max_points) {
    return absl::InvalidArgumentError(
        absl::StrCat("cloud has ", n, " points, more than the limit of ", limits.max_points));
  }
  if (message.data().size() != n * stride) {
    return absl::InvalidArgumentError(absl::StrCat("cloud data is ", message.data().size(), " bytes but ", n,
                                                   " points of ", stride, " bytes need ", n * stride));
  }
  const uint32_t floats_per_point = stride / kFloatBytes;
  const char* in = message.data().data();
  for (uint64_t i = 0; i < n; ++i) {
    float values[5];
    std::memcpy(values, in, stride);
    in += stride;
    // NaN fails every comparison, so one range test per coordinate catches NaN, Inf and absurd values.
    for (int k = 0; k < 3; ++k) {
      if (!(std::fabs(values[k]) <= limits.max_abs_coordinate_m)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "cloud point ", i,
            std::isfinite(values[k]) ? absl::StrCat(" is farther than ", limits.max_abs_coordinate_m,
                                                    " m from the frame origin")
                                     : std::string(" has a NaN or infinite value")));
      }
    }
    if (!std::isfinite(values[3])) {
      return absl::InvalidArgumentError(absl::StrCat("cloud point ", i, " has a NaN or infinite value"));
    }
    if (floats_per_point == 5 && !(std::isfinite(values[4]) && values[4] == std::floor(values[4]))) {
      return absl::InvalidArgumentError(absl::StrCat("cloud point ", i, " has a ring or id that is not a whole number"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<PointCloud> DecodeCloud(const v1::PointCloud& message, const CloudLimits& limits) {
  if (absl::Status status = ValidateCloud(message, limits); !status.ok()) return status;
  const uint32_t stride = PointStrideBytes(message.layout());
  const uint64_t n = message.point_count();
  PointCloud cloud;
  cloud.frame = message.frame();
  cloud.points.resize(n);
  std::vector<int32_t>* extra = nullptr;
  if (message.layout() == v1::POINT_LAYOUT_XYZIR) extra = &cloud.rings;
  if (message.layout() == v1::POINT_LAYOUT_XYZI_ID) extra = &cloud.object_ids;
  if (extra != nullptr) extra->resize(n);
  const char* in = message.data().data();
  for (uint64_t i = 0; i < n; ++i) {
    std::memcpy(&cloud.points[i], in, 4 * kFloatBytes);
    if (extra != nullptr) {
      float value = 0.0f;
      std::memcpy(&value, in + 4 * kFloatBytes, kFloatBytes);
      (*extra)[i] = static_cast<int32_t>(value);
    }
    in += stride;
  }
  return cloud;
}

}  // namespace rackscan
