#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_MEASUREMENT_MODEL_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_MEASUREMENT_MODEL_H_

// The vehicle measurement model interface and its factory. Two backends:
//   - LikelihoodFieldModel (likelihood_field_model.h): Chen et al.'s model on the raw obstacle points;
//   - VirtualScanRayModel (virtual_scan_ray_model.h): Petrovskaya & Thrun's model on the original virtual
//     scan's nearest range per segment.
// A vehicle is a rectangle of fixed length and width (from the options) at a planar pose in the map frame,
// x along its length.

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "common/geometry.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/virtual_scan.h"

namespace rackscan::vehicle_detection {

// What a model may look at for one scan. The caller keeps the pointee alive during the evaluations.
struct ScanEvidence {
  std::vector<Eigen::Vector2d> points_map_m;        // Obstacle points near the hypotheses, map frame.
  Eigen::Vector2d viewpoint_map_m = Eigen::Vector2d::Zero();  // Where the lidar looked from, map frame.
  const VirtualScan* virtual_scan = nullptr;        // The scan's virtual scan (needed by the ray model).
  Pose2 map_from_vehicle;                           // Pose at which `virtual_scan` was taken.
};

// A returned log-likelihood this low means "impossible" (e.g. the rectangle contains the viewpoint).
constexpr double kImpossibleLogLikelihood = -1e30;

class VehicleMeasurementModel {
 public:
  virtual ~VehicleMeasurementModel() = default;
  // log p(Z | X) up to an additive constant for the vehicle rectangle centred at `vehicle_map` (x along the
  // length). Deterministic and thread-safe (const, no shared mutable state).
  virtual double LogLikelihood(const Pose2& vehicle_map, const ScanEvidence& evidence) const = 0;
  // Number of points of `evidence` on the rectangle inflated by half the surface thickness.
  int SupportPoints(const Pose2& vehicle_map, const ScanEvidence& evidence) const;
  virtual const char* Name() const = 0;
  const MeasurementModelOptions& options() const { return options_; }

 protected:
  explicit VehicleMeasurementModel(const MeasurementModelOptions& options) : options_(options) {}
  MeasurementModelOptions options_;
};

// kImproved -> LikelihoodFieldModel, kOriginal -> VirtualScanRayModel. The options must be valid
// (ValidateOptions).
std::unique_ptr<VehicleMeasurementModel> CreateMeasurementModel(VirtualScanType type,
                                                                const MeasurementModelOptions& options);

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_MEASUREMENT_MODEL_H_
