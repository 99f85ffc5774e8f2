#include "services/sensing/frame_import.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/cloud_codec.h"
#include "common/testing/temp_dir.h"

namespace rackscan::sensing {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Each test imports from a directory of its own, removed when the test ends.
class FrameImportTest : public ::testing::Test {
 protected:
  // A new, empty directory `name` in the test's directory.
  fs::path FreshDir(const std::string& name) const {
    const fs::path dir = fs::path(dir_.path()) / name;
    fs::create_directories(dir);
    return dir;
  }

 private:
  const rackscan::testing::ScopedTempDir dir_{"frame_import_test"};
};

TEST_F(FrameImportTest, ReadsKittiRawSequence) {
  const fs::path root = FreshDir("kitti_seq");
  fs::create_directories(root / "velodyne_points/data");
  fs::create_directories(root / "image_02/data");
  fs::create_directories(root / "oxts/data");
  std::ofstream(root / "velodyne_points/timestamps.txt")
      << "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.064389445\n";
  for (int i = 0; i < 2; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%010d", i);
    const float points[8] = {1.0f + i, 2, 3, 0.5f, -1, -2, -3, 0.25f};
    std::ofstream(root / "velodyne_points/data" / (std::string(name) + ".bin"), std::ios::binary)
        .write(reinterpret_cast<const char*>(points), sizeof(points));
    cv::imwrite((root / "image_02/data" / (std::string(name) + ".png")).string(), cv::Mat(6, 8, CV_8UC3, cv::Scalar(i)));
    // lat lon alt roll pitch yaw, then the rest of the 30 oxts values.
    std::ofstream(root / "oxts/data" / (std::string(name) + ".txt"))
        << "49.0 " << (8.4 + i * 1e-5) << " 112.0 0.0 0.0 0.5 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
  }
  auto frames = ImportKittiRaw(root.string(), "kitti", 0);
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(frames->size(), 2u);
  const v1::Frame& second = (*frames)[1];
  EXPECT_EQ(second.stamp_ns() - (*frames)[0].stamp_ns(), 100000000);
  auto cloud = DecodeCloud(second.cloud());
  ASSERT_TRUE(cloud.ok());
  ASSERT_EQ(cloud->size(), 2u);
  EXPECT_FLOAT_EQ(cloud->points[0].x, 2.0f);
  EXPECT_EQ(second.image().width(), 8u);
  // 1e-5 degrees of longitude at 49 degrees north is about 0.73 m east of the first pose.
  EXPECT_NEAR(second.pose().pose().translation().x(), 0.73, 0.01);
  EXPECT_NEAR((*frames)[0].pose().pose().translation().x(), 0.0, 1e-9);
}

TEST_F(FrameImportTest, ReadsAsciiAndBinaryPcdAndRefusesCompressed) {
  const fs::path dir = FreshDir("pcd");
  std::ofstream(dir / "a.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                  "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 0.5\n4 5 6 1\n";
  {
    std::ofstream binary(dir / "b.pcd", std::ios::binary);
    binary << "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\n"
              "POINTS 1\nDATA binary\n";
    const float xyz[3] = {7, 8, 9};
    const uint32_t rgb = 0xffffff;
    binary.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
    binary.write(reinterpret_cast<const char*>(&rgb), sizeof(rgb));
  }
  auto ascii = ReadPcd((dir / "a.pcd").string());
  ASSERT_TRUE(ascii.ok()) << ascii.status();
  EXPECT_FLOAT_EQ(ascii->points[1].y, 5.0f);
  EXPECT_FLOAT_EQ(ascii->points[0].intensity, 0.5f);
  auto binary = ReadPcd((dir / "b.pcd").string());
  ASSERT_TRUE(binary.ok()) << binary.status();
  EXPECT_FLOAT_EQ(binary->points[0].z, 9.0f);
  auto frames = ImportPcdFolder(dir.string(), "agv-1", 10.0, 0);
  ASSERT_TRUE(frames.ok());
  EXPECT_EQ(frames->size(), 2u);

  std::ofstream(dir / "c.pcd") << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n";
  EXPECT_EQ(ReadPcd((dir / "c.pcd").string()).status().code(), absl::StatusCode::kUnimplemented);
  std::ofstream(dir / "d.pcd") << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n     \n";
  EXPECT_THAT(ReadPcd((dir / "d.pcd").string()).status().message(), HasSubstr("point 1 has too few values"));
  // A header that declares more points than the data can hold is refused before anything is allocated
  // (4e12 points once aborted the import with bad_alloc).
  std::ofstream(dir / "e.pcd") << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 4000000000000\nDATA ascii\n1 2 3\n";
  const absl::Status huge = ReadPcd((dir / "e.pcd").string()).status();
  EXPECT_EQ(huge.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(huge.message(), HasSubstr("declares 4000000000000 points"));
  std::ofstream(dir / "f.pcd", std::ios::binary) << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA binary\n"
                                                 << std::string(12, '\0');
  EXPECT_THAT(ReadPcd((dir / "f.pcd").string()).status().message(), HasSubstr("hold at most 1"));
}

// A timestamps file shorter than the data, or with a blank line, is refused: frames past its end would get
// made-up 1970 stamps among real ones, and a blank line would shift every later stamp onto the wrong frame.
// A file name that is no frame number ("-000000005") is no frame.
TEST_F(FrameImportTest, RefusesKittiTimestampsThatDoNotCoverEveryFrame) {
  const fs::path root = FreshDir("kitti_short_stamps");
  fs::create_directories(root / "velodyne_points/data");
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%010d", i);
    const float points[4] = {1, 2, 3, 0.5f};
    std::ofstream(root / "velodyne_points/data" / (std::string(name) + ".bin"), std::ios::binary)
        .write(reinterpret_cast<const char*>(points), sizeof(points));
  }
  std::ofstream(root / "velodyne_points/data" / "-000000005.bin", std::ios::binary) << std::string(16, '\0');
  std::ofstream(root / "velodyne_points/timestamps.txt")
      << "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.064389445\n";
  absl::Status status = ImportKittiRaw(root.string(), "kitti", 0).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("has 2 timestamps, but there are data files up to frame 2"));
  std::ofstream(root / "velodyne_points/timestamps.txt")
      << "2011-09-26 13:02:25.964389445\n\n2011-09-26 13:02:26.064389445\n2011-09-26 13:02:26.164389445\n";
  status = ImportKittiRaw(root.string(), "kitti", 0).status();
  EXPECT_THAT(status.message(), HasSubstr(":2: blank line"));
  std::ofstream(root / "velodyne_points/timestamps.txt")
      << "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.064389445\n2011-09-26 13:02:26.164389445\n";
  absl::StatusOr<std::vector<v1::Frame>> frames = ImportKittiRaw(root.string(), "kitti", 0);
  ASSERT_TRUE(frames.ok()) << frames.status();
  EXPECT_EQ(frames->size(), 3u) << "the negative name is no frame";
}

TEST_F(FrameImportTest, ReadsImageSequenceWithPoses) {
  const fs::path dir = FreshDir("images");
  cv::imwrite((dir / "f0.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(9)));
  std::ofstream(dir / "poses.csv") << "stamp_ns,image,x,y,z,qw,qx,qy,qz\n1000,f0.png,1,2,0,1,0,0,0\n";
  auto frames = ImportImageSequence((dir / "poses.csv").string(), "agv-1", 0);
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].stamp_ns(), 1000);
  EXPECT_DOUBLE_EQ((*frames)[0].pose().pose().translation().y(), 2.0);
  std::ofstream(dir / "bad.csv") << "time,file\n";
  EXPECT_EQ(ImportImageSequence((dir / "bad.csv").string(), "agv-1", 0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::sensing
