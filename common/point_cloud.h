#ifndef RACKSCAN_COMMON_POINT_CLOUD_H_
#define RACKSCAN_COMMON_POINT_CLOUD_H_

// The one point-cloud type of the project. It travels as packed little-endian float32 (see
// proto/rackscan/v1/sensor.proto and common/cloud_codec.h).

#include <cstdint>
#include <string>
#include <vector>

namespace rackscan {

struct CloudPoint {
  float x = 0.0f;  // metres
  float y = 0.0f;
  float z = 0.0f;
  float intensity = 0.0f;  // 0..1
};

struct PointCloud {
  // The frame the points are in, e.g. "base_link".
  std::string frame;
  std::vector<CloudPoint> points;
  // Either empty or one entry per point: the laser ring (0 = lowest).
  std::vector<int32_t> rings;
  // Either empty or one entry per point: the simulator's ground-truth object id, -1 for none.
  std::vector<int32_t> object_ids;

  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_POINT_CLOUD_H_
