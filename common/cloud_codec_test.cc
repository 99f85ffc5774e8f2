#include "common/cloud_codec.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan {
namespace {

using ::testing::HasSubstr;

PointCloud ThreePoints() {
  PointCloud cloud;
  cloud.frame = "base_link";
  cloud.points = {{1.0f, 2.0f, 3.0f, 0.5f}, {-4.0f, 0.0f, 0.25f, 1.0f}, {10.0f, -10.0f, 2.0f, 0.0f}};
  return cloud;
}

TEST(CloudCodecTest, RoundTripsXyzi) {
  const absl::StatusOr<v1::PointCloud> message = EncodeCloud(ThreePoints());
  ASSERT_TRUE(message.ok()) << message.status();
  EXPECT_EQ(message->layout(), v1::POINT_LAYOUT_XYZI);
  EXPECT_EQ(message->data().size(), 3u * 16u);
  const absl::StatusOr<PointCloud> decoded = DecodeCloud(*message);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->frame, "base_link");
  ASSERT_EQ(decoded->size(), 3u);
  EXPECT_FLOAT_EQ(decoded->points[1].x, -4.0f);
  EXPECT_FLOAT_EQ(decoded->points[1].z, 0.25f);
  EXPECT_FLOAT_EQ(decoded->points[0].intensity, 0.5f);
  EXPECT_TRUE(decoded->rings.empty());
}

TEST(CloudCodecTest, RoundTripsRingsAndObjectIds) {
  PointCloud with_rings = ThreePoints();
  with_rings.rings = {0, 31, 63};
  auto message = EncodeCloud(with_rings);
  ASSERT_TRUE(message.ok());
  EXPECT_EQ(message->layout(), v1::POINT_LAYOUT_XYZIR);
  auto decoded = DecodeCloud(*message);
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded->rings, with_rings.rings);

  PointCloud with_ids = ThreePoints();
  with_ids.object_ids = {-1, 7, 123456};
  message = EncodeCloud(with_ids);
  ASSERT_TRUE(message.ok());
  EXPECT_EQ(message->layout(), v1::POINT_LAYOUT_XYZI_ID);
  decoded = DecodeCloud(*message);
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded->object_ids, with_ids.object_ids);
}

TEST(CloudCodecTest, EncodeRejectsMismatchedRings) {
  PointCloud cloud = ThreePoints();
  cloud.rings = {1};
  const auto message = EncodeCloud(cloud);
  EXPECT_EQ(message.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(message.status().message(), HasSubstr("rings"));
}

TEST(CloudCodecTest, RejectsNanPointAndNamesIt) {
  PointCloud cloud = ThreePoints();
  cloud.points[2].y = std::numeric_limits<float>::quiet_NaN();
  const auto message = EncodeCloud(cloud);
  ASSERT_TRUE(message.ok());
  const auto decoded = DecodeCloud(*message);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("point 2"));
}

TEST(CloudCodecTest, AnUnknownLayoutIsNamedByItsNumber) {
  const auto message = EncodeCloud(ThreePoints());
  ASSERT_TRUE(message.ok());
  v1::PointCloud odd = *message;
  odd.set_layout(static_cast<v1::PointLayout>(9));
  const auto decoded = DecodeCloud(odd);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("cloud layout 9 (unknown) is not a point layout"));
}

TEST(CloudCodecTest, RejectsInfiniteIntensity) {
  PointCloud cloud = ThreePoints();
  cloud.points[0].intensity = std::numeric_limits<float>::infinity();
  const auto decoded = DecodeCloud(*EncodeCloud(cloud));
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CloudCodecTest, RejectsTruncatedData) {
  auto message = EncodeCloud(ThreePoints());
  ASSERT_TRUE(message.ok());
  message->mutable_data()->resize(message->data().size() - 3);
  const auto decoded = DecodeCloud(*message);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("bytes"));
}

TEST(CloudCodecTest, RejectsAbsurdPointCount) {
  v1::PointCloud message;
  message.set_layout(v1::POINT_LAYOUT_XYZI);
  message.set_point_count(4000000000u);
  const auto decoded = DecodeCloud(message);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("limit"));
}

TEST(CloudCodecTest, RejectsUnknownLayout) {
  v1::PointCloud message;
  message.set_point_count(0);
  EXPECT_EQ(DecodeCloud(message).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CloudCodecTest, RejectsFarPointsAndFractionalRings) {
  PointCloud far = ThreePoints();
  far.points[0].x = 5000.0f;
  EXPECT_EQ(DecodeCloud(*EncodeCloud(far)).status().code(), absl::StatusCode::kInvalidArgument);

  auto message = EncodeCloud(ThreePoints());
  ASSERT_TRUE(message.ok());
  // Rewrite as XYZIR with a fractional ring value.
  v1::PointCloud with_ring;
  with_ring.set_layout(v1::POINT_LAYOUT_XYZIR);
  with_ring.set_point_count(1);
  float values[5] = {1, 2, 3, 0.5f, 2.5f};
  with_ring.set_data(reinterpret_cast<const char*>(values), sizeof(values));
  EXPECT_EQ(DecodeCloud(with_ring).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CloudCodecTest, AcceptsEmptyCloud) {
  PointCloud empty;
  const auto decoded = DecodeCloud(*EncodeCloud(empty));
  ASSERT_TRUE(decoded.ok());
  EXPECT_TRUE(decoded->empty());
}

}  // namespace
}  // namespace rackscan
