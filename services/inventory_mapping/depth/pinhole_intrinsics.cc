#include "services/inventory_mapping/depth/pinhole_intrinsics.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace rackscan::depth {
namespace {

// Tolerance on R^T R = I and det R = 1 for a rotation given in double precision.
constexpr double kRotationTolerance = 1e-6;

}  // namespace

absl::Status ValidatePinholeIntrinsics(const PinholeIntrinsics& intrinsics) {
  const auto bad = [](const char* field, double value, const char* need) {
    return absl::InvalidArgumentError(absl::StrCat("PinholeIntrinsics.", field, " must be ", need, ", got ", value));
  };
  if (!std::isfinite(intrinsics.fx_px) || intrinsics.fx_px <= 0.0)
    return bad("fx_px", intrinsics.fx_px, "finite and > 0");
  if (!std::isfinite(intrinsics.fy_px) || intrinsics.fy_px <= 0.0)
    return bad("fy_px", intrinsics.fy_px, "finite and > 0");
  if (!std::isfinite(intrinsics.cx_px)) return bad("cx_px", intrinsics.cx_px, "finite");
  if (!std::isfinite(intrinsics.cy_px)) return bad("cy_px", intrinsics.cy_px, "finite");
  if (intrinsics.width_px <= 0 || intrinsics.width_px > kMaxImageSidePx) {
    return bad("width_px", intrinsics.width_px, "in [1, 16384]");
  }
  if (intrinsics.height_px <= 0 || intrinsics.height_px > kMaxImageSidePx) {
    return bad("height_px", intrinsics.height_px, "in [1, 16384]");
  }
  return absl::OkStatus();
}

absl::Status ValidateRigidTransform(const Rigid3& transform, const char* name) {
  if (!transform.matrix().allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(name, " has a non-finite entry"));
  }
  const Eigen::Matrix3d rotation = transform.linear();
  const double orthonormality_error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality_error > kRotationTolerance || std::abs(rotation.determinant() - 1.0) > kRotationTolerance) {
    return absl::InvalidArgumentError(absl::StrCat(name, " is not a rigid transform: its rotation part is off by ",
                                                   orthonormality_error, " from orthonormal, determinant ",
                                                   rotation.determinant()));
  }
  return absl::OkStatus();
}

}  // namespace rackscan::depth
