#ifndef RACKSCAN_SERVICES_SENSING_FRAME_IMPORT_H_
#define RACKSCAN_SERVICES_SENSING_FRAME_IMPORT_H_

// Turns recorded real data into rackscan.v1.Frame sequences, oldest first:
// - KITTI raw sequences: velodyne_points/data/*.bin (float32 x,y,z,reflectance), image_02/data/*.png and
//   oxts/data/*.txt (GPS/IMU; converted to a local metric map frame by the Mercator projection of the KITTI
//   devkit, origin at the first pose), with stamps from velodyne_points/timestamps.txt. Any of the three may
//   be missing; frames are indexed by file number.
// - PCD files (ASCII or binary, float x y z [intensity]) in a folder, one frame each, stamped at a fixed rate.
// - Image sequences with a pose CSV: header `stamp_ns,image,x,y,z,qw,qx,qy,qz`, image paths relative to the CSV.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/point_cloud.h"
#include "rackscan/v1/sensor.pb.h"

namespace rackscan::sensing {

absl::StatusOr<std::vector<v1::Frame>> ImportKittiRaw(const std::string& sequence_dir, const std::string& vehicle_id,
                                                      int max_frames);

// Reads one PCD file into a cloud. INVALID_ARGUMENT for a malformed header or data; UNIMPLEMENTED for
// binary_compressed data.
absl::StatusOr<PointCloud> ReadPcd(const std::string& path);
absl::StatusOr<std::vector<v1::Frame>> ImportPcdFolder(const std::string& folder, const std::string& vehicle_id,
                                                       double rate_hz, int max_frames);

absl::StatusOr<std::vector<v1::Frame>> ImportImageSequence(const std::string& pose_csv, const std::string& vehicle_id,
                                                           int max_frames);

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_FRAME_IMPORT_H_
