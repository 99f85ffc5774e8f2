#ifndef RACKSCAN_SERVICES_VEHICLE_DETECTION_LIKELIHOOD_FIELD_MODEL_H_
#define RACKSCAN_SERVICES_VEHICLE_DETECTION_LIKELIHOOD_FIELD_MODEL_H_

// Chen et al.'s likelihood-field vehicle measurement model (Sec. III-B). Each point q_i is a 2D Gaussian of
// standard deviation sigma (Eq. 1), taken into the vehicle frame by T_{x,y,theta} (Eq. 3). Four regions of
// the vehicle frame (x along the length, half sizes L/2, W/2, surface thickness Delta, outside margin m):
//   R0  the visible length surface: a strip of thickness Delta centred on the visible long edge,
//       x in [-(L+Delta)/2, (L+Delta)/2];
//   R1  the visible width surface: a strip of thickness Delta centred on the visible short edge, over the
//       whole edge y in [-(W+Delta)/2, (W+Delta)/2] except the corner square R0 already covers;
//   R2  the inside: the rectangle shrunk by Delta/2 on every side;
//   R3  the outside: the ring between the rectangle grown by Delta/2 and grown by Delta/2 + m.
// An edge is visible when the angle between its orientation vector (edge centre -> viewpoint) and its
// outward normal is below pi/2. With I(q, R) the Gaussian's mass over R (Eq. 4, by erf),
//   log p(q_i | X) = alpha * sum_j c_j I(q_i, R_j) + log eta_i,   alpha = 1 / sqrt(sum_k c_k^2 |R_k|),
// summed over the visible regions (the paper prints the sum from k = 1; we sum over all regions used), and
// log p(Z | X) = sum_i log p(q_i | X) (Eq. 2), with the constants eta_i dropped.

#include <Eigen/Core>

#include "services/vehicle_detection/measurement_model.h"

namespace rackscan::vehicle_detection {

// erf by table lookup with linear interpolation; |error| < 1e-6 everywhere. Thread-safe.
double FastErf(double x);

// Eq. 4 literally: the integral of the Gaussian at `point` (sigma) over the axis-aligned rectangle
// [x_min, x_max] x [y_min, y_max] as I_D + I_B - I_A - I_C, where I_P = 1/4 (1 + erf((x - x_P) / (sqrt 2
// sigma))) (1 + erf((y - y_P) / (sqrt 2 sigma))) is the mass of the quarter plane extending to +infinity from
// corner P, with D = (x_min, y_min), B = (x_max, y_max), A = (x_max, y_min), C = (x_min, y_max); std::erf.
double RectangleIntegralByQuarterPlanes(const Eigen::Vector2d& point, double x_min, double x_max, double y_min,
                                        double y_max, double sigma_m);

// The integrals of one point over the four regions, and which surfaces were visible.
struct RegionIntegrals {
  double length_surface = 0.0;  // I(q, R0), 0 when no long edge is visible.
  double width_surface = 0.0;   // I(q, R1), 0 when no short edge is visible.
  double inside = 0.0;          // I(q, R2)
  double outside = 0.0;         // I(q, R3)
  bool length_surface_visible = false;
  bool width_surface_visible = false;
  bool viewpoint_inside = false;  // The viewpoint lies in the rectangle: no edge is visible.
};

class LikelihoodFieldModel : public VehicleMeasurementModel {
 public:
  explicit LikelihoodFieldModel(const MeasurementModelOptions& options);

  double LogLikelihood(const Pose2& vehicle_map, const ScanEvidence& evidence) const override;
  const char* Name() const override { return "likelihood_field"; }

  // The four integrals of one map-frame point for the rectangle at `vehicle_map` seen from `viewpoint_map`.
  RegionIntegrals Integrals(const Pose2& vehicle_map, const Eigen::Vector2d& point_map,
                            const Eigen::Vector2d& viewpoint_map) const;
  // alpha for the given visibility.
  double Alpha(bool length_surface_visible, bool width_surface_visible) const;
};

}  // namespace rackscan::vehicle_detection

#endif  // RACKSCAN_SERVICES_VEHICLE_DETECTION_LIKELIHOOD_FIELD_MODEL_H_
