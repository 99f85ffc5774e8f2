#ifndef RACKSCAN_SERVICES_SENSING_FRAME_VALIDATOR_H_
#define RACKSCAN_SERVICES_SENSING_FRAME_VALIDATOR_H_

// Checks one frame on its own (stamps across frames are the hub's business): a well-formed vehicle id, a
// positive stamp, something to carry, a finite pose with a unit quaternion, a cloud and image that decode
// within the limits, and camera intrinsics that match the image.

#include <string>

#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "rackscan/v1/sensing.pb.h"
#include "rackscan/v1/sensor.pb.h"

namespace rackscan::sensing {

struct FrameLimits {
  CloudLimits cloud;
  ImageLimits image;
  // false: images are checked structurally (common/image_codec.h ValidateImageStructure: sizes, checksums,
  // truncation) at a fraction of the cost; true: every image is fully decoded as well.
  bool full_image_decode = false;
};

struct FrameVerdict {
  bool accepted = true;
  v1::FrameRejection rejection = v1::FRAME_REJECTION_UNSPECIFIED;
  // A sentence a person can act on; empty when accepted.
  std::string reason;

  static FrameVerdict Accept() { return FrameVerdict(); }
  static FrameVerdict Reject(v1::FrameRejection rejection, std::string reason) {
    return FrameVerdict{false, rejection, std::move(reason)};
  }
};

FrameVerdict ValidateFrame(const v1::Frame& frame, const FrameLimits& limits);

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_FRAME_VALIDATOR_H_
