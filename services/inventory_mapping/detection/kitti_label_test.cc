#include "services/inventory_mapping/detection/kitti_label.h"

#include <cstdlib>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::detection {
namespace {

TEST(KittiLabelTest, ParsesTypeOcclusionAndTheTwoDimensionalBox) {
  absl::StatusOr<std::vector<KittiObject>> objects = ParseKittiLabels(
      "Car 0.00 2 -1.02 711.07 170.35 860.12 238.49 1.49 1.63 4.16 4.38 1.45 17.80 -0.79\n"
      "\n"
      "DontCare -1 -1 -10 329.73 176.00 403.77 189.23 -1 -1 -1 -1000 -1000 -1000 -10\n");
  ASSERT_TRUE(objects.ok()) << objects.status();
  ASSERT_EQ(objects->size(), 2u);
  EXPECT_EQ((*objects)[0].type, "Car");
  EXPECT_EQ((*objects)[0].occluded, 2);
  EXPECT_FLOAT_EQ((*objects)[0].box.x_min, 711.07f);
  EXPECT_FLOAT_EQ((*objects)[0].box.y_min, 170.35f);
  EXPECT_FLOAT_EQ((*objects)[0].box.x_max, 860.12f);
  EXPECT_FLOAT_EQ((*objects)[0].box.y_max, 238.49f);
  EXPECT_EQ((*objects)[1].type, "DontCare");
  EXPECT_FLOAT_EQ((*objects)[1].truncated, -1.0f);
}

TEST(KittiLabelTest, RejectsShortLinesAndBadNumbersNamingTheLine) {
  absl::StatusOr<std::vector<KittiObject>> short_line = ParseKittiLabels("Car 0.00 0 -1.58 587.27 175.34\n");
  ASSERT_FALSE(short_line.ok());
  EXPECT_EQ(short_line.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(short_line.status().message(), ::testing::HasSubstr("line 1"));

  absl::StatusOr<std::vector<KittiObject>> bad_number =
      ParseKittiLabels("\nCar 0.00 0 -1.58 x 175.34 666.88 250.56 1.56 1.65 3.69 0.34 1.64 16.95 -1.56\n");
  ASSERT_FALSE(bad_number.ok());
  EXPECT_THAT(bad_number.status().message(), ::testing::HasSubstr("line 2"));
}

TEST(KittiLabelTest, ReadsTheSharedLabelFile) {
  const char* data_dir = std::getenv("RACKSCAN_SHARED_DATA_DIR");
  ASSERT_NE(data_dir, nullptr) << "RACKSCAN_SHARED_DATA_DIR is not set (run through ctest)";
  absl::StatusOr<std::vector<KittiObject>> objects = ReadKittiLabels(std::string(data_dir) + "/kitti_image/002155.txt");
  ASSERT_TRUE(objects.ok()) << objects.status();
  EXPECT_EQ(objects->size(), 15u);  // 12 Car, 1 Van, 2 DontCare
  EXPECT_EQ((*objects)[1].type, "Van");

  absl::StatusOr<std::vector<KittiObject>> missing = ReadKittiLabels(std::string(data_dir) + "/no_such_label.txt");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace rackscan::detection
