#include "services/sensing/frame_validator.h"

#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/vehicle_id.h"
#include "services/sensing/test_frames.h"

namespace rackscan::sensing {
namespace {

using ::testing::HasSubstr;

TEST(FrameValidatorTest, AcceptsAWellFormedFrameAndEverySubset) {
  EXPECT_TRUE(ValidateFrame(MakeTestFrame({}), FrameLimits()).accepted);
  TestFrameSpec pose_only;
  pose_only.with_image = pose_only.with_cloud = false;
  EXPECT_TRUE(ValidateFrame(MakeTestFrame(pose_only), FrameLimits()).accepted);
  TestFrameSpec cloud_only;
  cloud_only.with_image = cloud_only.with_pose = false;
  EXPECT_TRUE(ValidateFrame(MakeTestFrame(cloud_only), FrameLimits()).accepted);
}

TEST(FrameValidatorTest, RejectsNanPointWithItsIndex) {
  v1::Frame frame = MakeTestFrame({});
  float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(frame.mutable_cloud()->mutable_data()->data() + 16 * 5 + 4, &nan, 4);
  const FrameVerdict verdict = ValidateFrame(frame, FrameLimits());
  EXPECT_FALSE(verdict.accepted);
  EXPECT_EQ(verdict.rejection, v1::FRAME_REJECTION_MALFORMED_CLOUD);
  EXPECT_THAT(verdict.reason, HasSubstr("point 5"));
}

TEST(FrameValidatorTest, RejectsTruncatedImage) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_image()->mutable_data()->resize(frame.image().data().size() / 3);
  const FrameVerdict verdict = ValidateFrame(frame, FrameLimits());
  EXPECT_EQ(verdict.rejection, v1::FRAME_REJECTION_MALFORMED_IMAGE);
}

TEST(FrameValidatorTest, RejectsOversizedCloudAndImage) {
  FrameLimits limits;
  limits.cloud.max_points = 100;
  EXPECT_EQ(ValidateFrame(MakeTestFrame({}), limits).rejection, v1::FRAME_REJECTION_TOO_LARGE);
  FrameLimits small_images;
  small_images.image.max_width = 32;
  EXPECT_EQ(ValidateFrame(MakeTestFrame({}), small_images).rejection, v1::FRAME_REJECTION_TOO_LARGE);
}

TEST(FrameValidatorTest, RejectsWrongCloudByteCount) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_cloud()->set_point_count(frame.cloud().point_count() + 1);
  const FrameVerdict verdict = ValidateFrame(frame, FrameLimits());
  EXPECT_EQ(verdict.rejection, v1::FRAME_REJECTION_MALFORMED_CLOUD);
  EXPECT_THAT(verdict.reason, HasSubstr("bytes"));
}

TEST(FrameValidatorTest, RejectsCameraThatDoesNotMatchTheImage) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_camera()->set_width(640);
  EXPECT_EQ(ValidateFrame(frame, FrameLimits()).rejection, v1::FRAME_REJECTION_MALFORMED_IMAGE);
  frame = MakeTestFrame({});
  frame.mutable_camera()->set_fx(-1);
  EXPECT_EQ(ValidateFrame(frame, FrameLimits()).rejection, v1::FRAME_REJECTION_MALFORMED_IMAGE);
}

TEST(FrameValidatorTest, RejectsMissingOrBrokenExtrinsics) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_camera()->clear_vehicle_from_camera();
  FrameVerdict verdict = ValidateFrame(frame, FrameLimits());
  EXPECT_EQ(verdict.rejection, v1::FRAME_REJECTION_MALFORMED_IMAGE);
  EXPECT_THAT(verdict.reason, HasSubstr("vehicle_from_camera"));
  frame = MakeTestFrame({});
  v1::LidarModel* lidar = frame.add_lidars();
  lidar->mutable_vehicle_from_lidar()->mutable_rotation()->set_w(1.0);
  lidar->set_max_range_m(100.0);
  EXPECT_TRUE(ValidateFrame(frame, FrameLimits()).accepted);
  lidar->mutable_vehicle_from_lidar()->mutable_translation()->set_x(std::numeric_limits<double>::quiet_NaN());
  verdict = ValidateFrame(frame, FrameLimits());
  EXPECT_EQ(verdict.rejection, v1::FRAME_REJECTION_MALFORMED_CLOUD);
  EXPECT_THAT(verdict.reason, HasSubstr("lidars[0] vehicle_from_lidar"));
  lidar->mutable_vehicle_from_lidar()->mutable_translation()->set_x(0.0);
  lidar->set_max_range_m(-1.0);
  EXPECT_EQ(ValidateFrame(frame, FrameLimits()).rejection, v1::FRAME_REJECTION_MALFORMED_CLOUD);
}

TEST(FrameValidatorTest, RejectsBadPoseIdAndEmptyFrames) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_pose()->mutable_pose()->mutable_rotation()->set_w(0);
  EXPECT_EQ(ValidateFrame(frame, FrameLimits()).rejection, v1::FRAME_REJECTION_MALFORMED_POSE);
  frame = MakeTestFrame({});
  frame.mutable_pose()->mutable_pose()->mutable_translation()->set_x(5e8);  // a localisation glitch
  EXPECT_EQ(ValidateFrame(frame, FrameLimits()).rejection, v1::FRAME_REJECTION_MALFORMED_POSE);

  TestFrameSpec bad_id;
  bad_id.vehicle_id = "AGV 1";
  EXPECT_EQ(ValidateFrame(MakeTestFrame(bad_id), FrameLimits()).rejection, v1::FRAME_REJECTION_UNKNOWN_VEHICLE);

  TestFrameSpec empty;
  empty.with_image = empty.with_cloud = empty.with_pose = false;
  EXPECT_EQ(ValidateFrame(MakeTestFrame(empty), FrameLimits()).rejection, v1::FRAME_REJECTION_EMPTY);

  TestFrameSpec unstamped;
  unstamped.stamp_ns = 0;
  EXPECT_EQ(ValidateFrame(MakeTestFrame(unstamped), FrameLimits()).rejection, v1::FRAME_REJECTION_LATE_STAMP);
}

TEST(FrameValidatorTest, VehicleIdRules) {
  EXPECT_TRUE(IsValidVehicleId("agv-1"));
  EXPECT_TRUE(IsValidVehicleId("7"));
  EXPECT_FALSE(IsValidVehicleId(""));
  EXPECT_FALSE(IsValidVehicleId("-agv"));
  EXPECT_FALSE(IsValidVehicleId("Agv"));
  EXPECT_FALSE(IsValidVehicleId(std::string(64, 'a')));
  EXPECT_TRUE(IsValidVehicleId(std::string(63, 'a')));
  // A message quotes a long id shortened, so it stays far within gRPC's 8 KiB of status metadata.
  EXPECT_THAT(InvalidVehicleIdMessage("AGV_1"), HasSubstr("'AGV_1' must be 1..63 lowercase letters"));
  const std::string message = InvalidVehicleIdMessage(std::string(9000, 'X'));
  EXPECT_LT(message.size(), 300u);
  EXPECT_THAT(message, HasSubstr("(9000 characters)"));
}

}  // namespace
}  // namespace rackscan::sensing

namespace rackscan::sensing {
namespace {

TEST(FrameValidatorTest, FullDecodeModeAlsoRejectsTruncatedImages) {
  v1::Frame frame = MakeTestFrame({});
  frame.mutable_image()->mutable_data()->resize(frame.image().data().size() - 20);
  FrameLimits limits;
  limits.full_image_decode = true;
  EXPECT_EQ(ValidateFrame(frame, limits).rejection, v1::FRAME_REJECTION_MALFORMED_IMAGE);
  EXPECT_TRUE(ValidateFrame(MakeTestFrame({}), limits).accepted);
}

}  // namespace
}  // namespace rackscan::sensing
