#ifndef RACKSCAN_SERVICES_SENSING_TEST_FRAMES_H_
#define RACKSCAN_SERVICES_SENSING_TEST_FRAMES_H_

// Frames for tests and the sensing evaluation: a seeded cloud and a textured image of the requested size.

#include <cstdint>
#include <string>

#include "rackscan/v1/sensor.pb.h"

namespace rackscan::sensing {

struct TestFrameSpec {
  std::string vehicle_id = "agv-1";
  uint64_t sequence = 0;
  int64_t stamp_ns = 1;
  uint32_t points = 1024;
  int image_width = 64;
  int image_height = 48;
  bool with_image = true;
  bool with_cloud = true;
  bool with_pose = true;
  uint64_t seed = 1;
};

v1::Frame MakeTestFrame(const TestFrameSpec& spec);

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_TEST_FRAMES_H_
