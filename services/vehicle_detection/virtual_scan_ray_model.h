#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_RAY_MODEL_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_RAY_MODEL_H_

// Petrovskaya & Thrun's vehicle measurement model on the original virtual scan (the baseline the paper
// improves on). Each segment's ray whose centre azimuth crosses the rectangle grown by the outside margin is
// scored by where its nearest measured range z falls, with r_out the range at which the ray enters the grown
// rectangle and r_s where it meets the vehicle's visible surface:
//   z < r_out                       occluded: the vehicle would be hidden     -> ray_occluded_score
//   r_out <= z < r_s - Delta/2      an obstacle in the free ring around it     -> ray_outside_score
//   |z - r_s| <= Delta/2            on the visible surface                     -> ray_surface_score
//   z > r_s + Delta/2               the ray passed through the vehicle         -> ray_inside_score
// A ray that crosses only the ring scores ray_outside_score when z falls in it. log p(Z | X) is the sum.
// Only the nearest range per segment is used, so a vehicle behind a lower object scores as occluded.

#include "services/vehicle_detection/measurement_model.h"

namespace rackscan::vehicle_detection {

class VirtualScanRayModel : public VehicleMeasurementModel {
 public:
  explicit VirtualScanRayModel(const MeasurementModelOptions& options) : VehicleMeasurementModel(options) {}

  // Needs evidence.virtual_scan; returns kImpossibleLogLikelihood without it or when the rectangle contains
  // the scan origin.
  double LogLikelihood(const Pose2& vehicle_map, const ScanEvidence& evidence) const override;
  const char* Name() const override { return "virtual_scan_rays"; }
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_VIRTUAL_SCAN_RAY_MODEL_H_
