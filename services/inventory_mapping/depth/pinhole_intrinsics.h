#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_PINHOLE_INTRINSICS_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_PINHOLE_INTRINSICS_H_

// A pinhole camera without distortion, in OpenCV's pixel convention (the one the simulator's camera uses):
// u to the right, v down, the centre of pixel (column i, row j) at (u, v) = (i, j). A camera-frame point
// (x right, y down, z forward; metres; z > 0) projects to u = fx * x / z + cx, v = fy * y / z + cy.

#include "absl/status/status.h"
#include "common/geometry.h"

namespace rackscan::depth {

struct PinholeIntrinsics {
  double fx_px = 320.0;  // focal length in pixels, > 0
  double fy_px = 320.0;
  double cx_px = 319.5;  // principal point in pixels
  double cy_px = 239.5;
  int width_px = 640;  // image size in pixels, > 0
  int height_px = 480;
};

// INVALID_ARGUMENT naming the field for non-finite values, non-positive focal lengths or image sizes, or an
// image larger than kMaxImageSidePx on a side.
absl::Status ValidatePinholeIntrinsics(const PinholeIntrinsics& intrinsics);

// INVALID_ARGUMENT when `transform` (named `name` in the message) has a non-finite entry or its linear
// part is not a rotation (orthonormal with determinant +1, to 1e-6).
absl::Status ValidateRigidTransform(const Rigid3& transform, const char* name);

inline constexpr int kMaxImageSidePx = 16384;

}  // namespace rackscan::depth

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DEPTH_PINHOLE_INTRINSICS_H_
