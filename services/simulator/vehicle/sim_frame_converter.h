#ifndef RACKSCAN_SERVICES_SIMULATOR_VEHICLE_SIM_FRAME_CONVERTER_H_
#define RACKSCAN_SERVICES_SIMULATOR_VEHICLE_SIM_FRAME_CONVERTER_H_

// Turns the simulator's in-process SensorFrame into the wire Frame a real AGV bridge would publish: the
// localization pose (with its noise, never the true pose), the camera image with intrinsics and extrinsics,
// and the merged lidar cloud in base_link with the rig's lidar models.

#include <cstdint>

#include "absl/status/statusor.h"
#include "rackscan/v1/sensor.pb.h"
#include "services/simulator/simulator.h"

namespace rackscan::sim {

struct FrameConversionOptions {
  // Added to the simulated time so stamps are Unix-epoch nanoseconds and stay increasing across restarts.
  int64_t epoch_offset_ns = 0;
  v1::ImageEncoding image_encoding = v1::IMAGE_ENCODING_JPEG;
  // One standard deviation of the localization noise, reported with the pose, metres.
  double position_sigma_m = 0.02;
};

absl::StatusOr<v1::Frame> ToWireFrame(const SensorFrame& frame, const SimulatorOptions& simulator_options,
                                      const FrameConversionOptions& options);

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_VEHICLE_SIM_FRAME_CONVERTER_H_
