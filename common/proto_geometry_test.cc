#include "common/proto_geometry.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace rackscan {
namespace {

TEST(ProtoGeometryTest, Pose3RoundTrips) {
  Rigid3 transform = Rigid3::Identity();
  transform.translation() = Eigen::Vector3d(1.0, -2.0, 0.5);
  transform.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix();
  const auto back = FromProto(ToProto(transform, "map", "base_link"));
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->isApprox(transform, 1e-9));
}

TEST(ProtoGeometryTest, RejectsZeroQuaternionAndNaN) {
  v1::Pose3 pose;  // all-zero quaternion
  EXPECT_EQ(FromProto(pose).status().code(), absl::StatusCode::kInvalidArgument);
  pose.mutable_rotation()->set_w(1.0);
  EXPECT_TRUE(FromProto(pose).ok());
  pose.mutable_translation()->set_x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(FromProto(pose).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ProtoGeometryTest, Pose2ComposeAndInverseAreConsistent) {
  const Pose2 a{1.0, 2.0, 0.5};
  const Pose2 identity = a.Compose(a.Inverse());
  EXPECT_NEAR(identity.x_m, 0.0, 1e-12);
  EXPECT_NEAR(identity.y_m, 0.0, 1e-12);
  EXPECT_NEAR(identity.yaw_rad, 0.0, 1e-12);
  const Eigen::Vector2d p = a.Apply(Eigen::Vector2d(1.0, 0.0));
  EXPECT_NEAR(p.x(), 1.0 + std::cos(0.5), 1e-12);
  EXPECT_NEAR(p.y(), 2.0 + std::sin(0.5), 1e-12);
  const auto back = FromProto(ToProto(a, "map"));
  ASSERT_TRUE(back.ok());
  EXPECT_DOUBLE_EQ(back->yaw_rad, 0.5);
}

TEST(ProtoGeometryTest, WrapAngleStaysInHalfOpenRange) {
  EXPECT_NEAR(WrapAngleRad(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngleRad(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngleRad(0.25), 0.25, 1e-12);
  EXPECT_NEAR(WrapAngleRad(-7.0), -7.0 + 2 * M_PI, 1e-12);
}

TEST(ProtoGeometryTest, CuboidRejectsNegativeSize) {
  Cuboid cuboid;
  cuboid.size_m = Eigen::Vector3d(1, -1, 1);
  EXPECT_EQ(FromProto(ToProto(cuboid, "map")).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan
