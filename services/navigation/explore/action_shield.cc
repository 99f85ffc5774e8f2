#include "services/navigation/explore/action_shield.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

// An ego pixel at or above this value is set (the images hold 0 or 1).
constexpr float kPixelOnThreshold = 0.5F;
// Inside the safety margin an action must gain at least this much room (metres) to count as moving away.
constexpr double kMinMarginGainM = 0.01;

}  // namespace

absl::StatusOr<ActionShield> ActionShield::Create(const ActionShieldOptions& options) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(options.kinematics);
  if (!model.ok()) return model.status();
  if (!IsValidFootprint(options.footprint) || !(options.step_duration_s > 0.0) || options.substeps < 1 ||
      !(options.safety_margin_m >= 0.0) || !(options.roomiest_tolerance_m >= 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "action shield: needs a footprint with radius > 0 and front_x_m >= rear_x_m, step_duration_s > 0, "
        "substeps >= 1, safety_margin_m >= 0 and roomiest_tolerance_m >= 0; got radius ",
        options.footprint.radius_m, ", step ", options.step_duration_s, " s, ", options.substeps, " substeps, margin ",
        options.safety_margin_m, " m, tolerance ", options.roomiest_tolerance_m, " m"));
  }
  return ActionShield(options, *model);
}

ShieldVerdict ActionShield::Check(const EgoImage& ego) const {
  const int size = ego.options().size_px;
  const double metres_per_pixel = ego.options().metres_per_pixel;
  // Distance from every pixel centre to the nearest obstacle pixel centre, in pixels.
  cv::Mat free_pixels(size, size, CV_8U);
  bool any_obstacle = false;
  for (int row = 0; row < size; ++row) {
    for (int column = 0; column < size; ++column) {
      const bool obstacle = ego.at(EgoImage::kObstacles, row, column) >= kPixelOnThreshold;
      free_pixels.at<uint8_t>(row, column) = obstacle ? 0 : 255;
      any_obstacle = any_obstacle || obstacle;
    }
  }
  cv::Mat distance_px;
  if (any_obstacle) cv::distanceTransform(free_pixels, distance_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  // In the vehicle frame (the image is centred on base_link and rotated with it), bilinear between pixel
  // centres, so that the margin changes smoothly along an arc.
  const double half_px = size / 2.0;
  auto clearance_m = [&](const Eigen::Vector2d& point_vehicle) {
    if (!any_obstacle) return std::numeric_limits<double>::infinity();
    // Continuous pixel coordinates with pixel centres at integers (ego_image.h: forward is up, left is column 0).
    const double r = half_px - point_vehicle.x() / metres_per_pixel - 0.5;
    const double c = half_px - point_vehicle.y() / metres_per_pixel - 0.5;
    if (!(r >= 0.0 && c >= 0.0 && r <= size - 1 && c <= size - 1)) return std::numeric_limits<double>::infinity();
    const int r0 = std::min(static_cast<int>(r), size - 2);
    const int c0 = std::min(static_cast<int>(c), size - 2);
    const double fr = r - r0;
    const double fc = c - c0;
    const double d = (1 - fr) * ((1 - fc) * distance_px.at<float>(r0, c0) + fc * distance_px.at<float>(r0, c0 + 1)) +
                     fr * ((1 - fc) * distance_px.at<float>(r0 + 1, c0) + fc * distance_px.at<float>(r0 + 1, c0 + 1));
    // Half a pixel is the obstacle pixel's own extent.
    return (d - 0.5) * metres_per_pixel;
  };

  ShieldVerdict verdict;
  const Pose2 start{0.0, 0.0, 0.0};
  verdict.current_margin_m = FootprintMargin(options_.footprint, start, clearance_m);
  for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
    const kinematics::DriveCommand command = *kinematics::CommandForAction(action);
    double margin = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= options_.substeps; ++k) {
      const Pose2 pose = model_.IntegrateUnchecked(start, command, options_.step_duration_s * k / options_.substeps);
      margin = std::min(margin, FootprintMargin(options_.footprint, pose, clearance_m));
    }
    verdict.margins_m[action] = margin;
  }
  // Inside the safety margin only actions that gain room are allowed.
  const bool inside = verdict.current_margin_m < options_.safety_margin_m;
  int best = 0;
  bool any_allowed = false;
  for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
    verdict.allowed[action] = inside ? verdict.margins_m[action] > verdict.current_margin_m + kMinMarginGainM
                                     : verdict.margins_m[action] >= options_.safety_margin_m;
    any_allowed = any_allowed || verdict.allowed[action];
    if (verdict.margins_m[action] > verdict.margins_m[best]) best = action;
  }
  if (!any_allowed) {
    for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
      verdict.allowed[action] = verdict.margins_m[action] >= verdict.margins_m[best] - options_.roomiest_tolerance_m;
    }
  }
  return verdict;
}

}  // namespace rackscan::navigation
