#include "services/vehicle_detection/fit_evaluation.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "services/vehicle_detection/synthetic_scan.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr double kSensorHeightM = 1.73;

std::string TempPath(const std::string& name) {
  const char* dir = std::getenv("TEST_TMPDIR");
  return std::string(dir != nullptr ? dir : "/tmp") + "/vdet_fit_" + std::to_string(::getpid()) + "_" + name;
}

// A KITTI-like scan: lidar at 1.73 m, two cars; writes FILE.bin (x, y, z, intensity[, ring]) and FILE.csv.
void WriteScene(const std::string& bin, const std::string& csv, int fields) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{12.0, 3.0, 0.4}, 4.4, 1.8, 1.5, 0.0});
  scene.boxes.push_back(testing::SyntheticBox{Pose2{-9.0, -5.0, -1.2}, 4.4, 1.8, 1.5, 0.0});
  testing::LidarSpec lidar;
  lidar.mount_in_vehicle_m = Eigen::Vector3d(0.0, 0.0, kSensorHeightM);
  const PointCloud cloud = testing::SimulateScan(scene, Pose2{}, {lidar}, 17);
  std::ofstream out(bin, std::ios::binary);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float values[5] = {cloud.points[i].x, cloud.points[i].y, cloud.points[i].z - static_cast<float>(kSensorHeightM),
                             cloud.points[i].intensity, static_cast<float>(cloud.rings[i])};
    out.write(reinterpret_cast<const char*>(values), fields * sizeof(float));
  }
  std::ofstream boxes(csv);
  boxes << "x,y,z,length,width,height,yaw\n";
  for (const auto& box : scene.boxes) {
    boxes << box.pose_map.x_m << "," << box.pose_map.y_m << "," << box.base_z_m + 0.5 * box.height_m - kSensorHeightM
          << "," << box.length_m << "," << box.width_m << "," << box.height_m << "," << box.pose_map.yaw_rad << "\n";
  }
}

TEST(FitEvaluationTest, FitsSyntheticCarsWithinCentimetres) {
  const std::string bin = TempPath("a.bin");
  const std::string csv = TempPath("a.csv");
  WriteScene(bin, csv, 4);
  const PointCloud cloud = *ReadPointFile(bin, 4);
  const std::vector<Cuboid> boxes = *ReadBoxCsv(csv);
  ASSERT_EQ(boxes.size(), 2u);
  FitEvaluationOptions options;
  options.detector.model.length_m = 4.4;
  const FitEvaluation evaluation = *EvaluateFits(cloud, boxes, options);
  EXPECT_EQ(evaluation.fitted_boxes, 2);
  EXPECT_LT(evaluation.median_center_error_m, 0.08);
  EXPECT_LT(evaluation.median_yaw_error_deg, 2.0);
  std::remove(bin.c_str());
  std::remove(csv.c_str());
}

TEST(FitEvaluationTest, RejectsMalformedFiles) {
  const std::string bin = TempPath("bad.bin");
  {
    std::ofstream out(bin, std::ios::binary);
    out << "abcdefghij";  // 10 bytes: not a whole number of 16-byte records.
  }
  EXPECT_EQ(ReadPointFile(bin, 4).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadPointFile(bin, 3).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadPointFile(TempPath("missing.bin"), 4).status().code(), absl::StatusCode::kNotFound);
  const std::string csv = TempPath("bad.csv");
  {
    std::ofstream out(csv);
    out << "x,y,z,length,width,height,yaw\n1,2,3,4,5\n";
  }
  const auto boxes = ReadBoxCsv(csv);
  EXPECT_EQ(boxes.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(boxes.status().message().find(":2:"), std::string::npos) << boxes.status();
  {
    std::ofstream out(csv);
    out << "a,b,c\n";
  }
  EXPECT_EQ(ReadBoxCsv(csv).status().code(), absl::StatusCode::kInvalidArgument);
  std::remove(bin.c_str());
  std::remove(csv.c_str());
}

TEST(FitEvalCommandTest, PrintsTheSummaryAsTheLastJsonLine) {
  const char* bin_dir = std::getenv("RACKSCAN_BIN_DIR");
  ASSERT_NE(bin_dir, nullptr) << "RACKSCAN_BIN_DIR is set by ctest";
  const std::string bin = TempPath("cmd.bin");
  const std::string csv = TempPath("cmd.csv");
  WriteScene(bin, csv, 5);
  const std::string command = std::string(bin_dir) + "/rackscan-eval fit --points " + bin +
                              " --point-fields 5 --boxes " + csv + " --length 4.4 --width 1.8 --json 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  while (fgets(buffer, sizeof(buffer), pipe) != nullptr) output += buffer;
  ASSERT_EQ(pclose(pipe), 0) << output;
  const std::string last = output.substr(output.find_last_of('\n', output.size() - 2) + 1);
  const nlohmann::json summary = nlohmann::json::parse(last);
  EXPECT_EQ(summary["boxes"], 2);
  EXPECT_LT(summary["median_center_error_m"].get<double>(), 0.08);
  EXPECT_LT(summary["median_yaw_error_deg"].get<double>(), 2.0);
  ASSERT_EQ(summary["per_box"].size(), 2u);
  EXPECT_GT(summary["per_box"][0]["points"].get<int>(), 50);

  // A malformed box file fails loudly.
  std::ofstream(csv) << "x,y\n";
  const std::string bad = std::string(bin_dir) + "/rackscan-eval fit --points " + bin + " --point-fields 5 --boxes " +
                          csv + " --json >/dev/null 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  std::remove(bin.c_str());
  std::remove(csv.c_str());
}

}  // namespace
}  // namespace rackscan::vehicle_detection
