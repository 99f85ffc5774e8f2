#include "services/vehicle_detection/measurement_model.h"

#include <cmath>

#include "services/vehicle_detection/likelihood_field_model.h"
#include "services/vehicle_detection/virtual_scan_ray_model.h"

namespace rackscan::vehicle_detection {

int VehicleMeasurementModel::SupportPoints(const Pose2& vehicle_map, const ScanEvidence& evidence) const {
  const double hx = 0.5 * (options_.length_m + options_.surface_thickness_m);
  const double hy = 0.5 * (options_.width_m + options_.surface_thickness_m);
  const double c = std::cos(vehicle_map.yaw_rad);
  const double s = std::sin(vehicle_map.yaw_rad);
  int count = 0;
  for (const Eigen::Vector2d& p : evidence.points_map_m) {
    const double dx = p.x() - vehicle_map.x_m;
    const double dy = p.y() - vehicle_map.y_m;
    if (std::abs(c * dx + s * dy) <= hx && std::abs(-s * dx + c * dy) <= hy) ++count;
  }
  return count;
}

std::unique_ptr<VehicleMeasurementModel> CreateMeasurementModel(VirtualScanType type,
                                                                const MeasurementModelOptions& options) {
  switch (type) {
    case VirtualScanType::kOriginal:
      return std::make_unique<VirtualScanRayModel>(options);
    case VirtualScanType::kImproved:
      break;
  }
  return std::make_unique<LikelihoodFieldModel>(options);
}

}  // namespace rackscan::vehicle_detection
