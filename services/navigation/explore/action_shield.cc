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

}  // namespace

absl::StatusOr<ActionShield> ActionShield::Create(const ActionShieldOptions& options) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(options.kinematics);
  if (!model.ok()) return model.status();
  if (!IsValidFootprint(options.footprint) || !(options.step_duration_s > 0.0) || options.substeps < 1 ||
      !(options.safety_margin_m >= 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "action shield: needs a footprint with radius > 0 and front_x_m >= rear_x_m, step_duration_s > 0, "
        "substeps >= 1 and safety_margin_m >= 0; got radius ",
        options.footprint.radius_m, ", step ", options.step_duration_s, " s, ", options.substeps, " substeps, margin ",
        options.safety_margin_m, " m"));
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
  // In the vehicle frame: the image is centred on base_link and rotated with it.
  auto clearance_m = [&](const Eigen::Vector2d& point_vehicle) {
    int row = 0;
    int column = 0;
    if (!any_obstacle || !ego.VehicleToPixel(point_vehicle, &row, &column)) {
      return std::numeric_limits<double>::infinity();
    }
    // Half a pixel is the obstacle pixel's own extent.
    return (distance_px.at<float>(row, column) - 0.5) * metres_per_pixel;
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
  const double required_m = std::min(options_.safety_margin_m, verdict.current_margin_m);
  int best = 0;
  bool any_allowed = false;
  for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
    verdict.allowed[action] = verdict.margins_m[action] >= required_m;
    any_allowed = any_allowed || verdict.allowed[action];
    if (verdict.margins_m[action] > verdict.margins_m[best]) best = action;
  }
  if (!any_allowed) verdict.allowed[best] = true;
  return verdict;
}

}  // namespace rackscan::navigation
