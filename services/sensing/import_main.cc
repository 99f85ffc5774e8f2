// rackscan-import (--kitti DIR | --pcd DIR | --images POSES.csv) --out LOG [--vehicle ID] [--max_frames N]
// Converts recorded real data into a frame log that rackscan-replay publishes (formats: frame_import.h).

#include <iostream>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "services/sensing/frame_import.h"
#include "services/sensing/frame_log.h"

ABSL_FLAG(std::string, kitti, "", "KITTI raw sequence folder (with velodyne_points, image_02, oxts).");
ABSL_FLAG(std::string, pcd, "", "Folder of .pcd files, one frame each.");
ABSL_FLAG(double, pcd_rate_hz, 10.0, "Stamp rate for PCD frames, Hz.");
ABSL_FLAG(std::string, images, "", "Pose CSV of an image sequence (stamp_ns,image,x,y,z,qw,qx,qy,qz).");
ABSL_FLAG(std::string, out, "", "Frame log to write.");
ABSL_FLAG(std::string, vehicle, "agv-1", "Vehicle id of the frames.");
ABSL_FLAG(int, max_frames, 0, "Stop after this many frames; 0 = all.");

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage("rackscan-import (--kitti DIR | --pcd DIR | --images CSV) --out LOG");
  absl::ParseCommandLine(argc, argv);
  const int sources = !absl::GetFlag(FLAGS_kitti).empty() + !absl::GetFlag(FLAGS_pcd).empty() +
                      !absl::GetFlag(FLAGS_images).empty();
  if (sources != 1 || absl::GetFlag(FLAGS_out).empty()) {
    std::cerr << "rackscan-import: give exactly one of --kitti, --pcd, --images, and --out\n";
    return 2;
  }
  const std::string vehicle = absl::GetFlag(FLAGS_vehicle);
  const int max_frames = absl::GetFlag(FLAGS_max_frames);
  absl::StatusOr<std::vector<rackscan::v1::Frame>> frames;
  if (!absl::GetFlag(FLAGS_kitti).empty()) {
    frames = rackscan::sensing::ImportKittiRaw(absl::GetFlag(FLAGS_kitti), vehicle, max_frames);
  } else if (!absl::GetFlag(FLAGS_pcd).empty()) {
    frames = rackscan::sensing::ImportPcdFolder(absl::GetFlag(FLAGS_pcd), vehicle, absl::GetFlag(FLAGS_pcd_rate_hz),
                                                max_frames);
  } else {
    frames = rackscan::sensing::ImportImageSequence(absl::GetFlag(FLAGS_images), vehicle, max_frames);
  }
  if (!frames.ok()) {
    std::cerr << "rackscan-import: " << frames.status().message() << "\n";
    return 1;
  }
  auto writer = rackscan::sensing::FrameLogWriter::Create(absl::GetFlag(FLAGS_out));
  if (!writer.ok()) {
    std::cerr << "rackscan-import: " << writer.status().message() << "\n";
    return 1;
  }
  for (const auto& frame : *frames) {
    if (absl::Status status = writer->Append(frame); !status.ok()) {
      std::cerr << "rackscan-import: " << status.message() << "\n";
      return 1;
    }
  }
  if (absl::Status status = writer->Flush(); !status.ok()) {
    std::cerr << "rackscan-import: " << status.message() << "\n";
    return 1;
  }
  std::cout << "wrote " << frames->size() << " frames to " << absl::GetFlag(FLAGS_out) << "\n";
  return 0;
}
