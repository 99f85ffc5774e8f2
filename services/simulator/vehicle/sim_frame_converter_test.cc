#include "services/simulator/vehicle/sim_frame_converter.h"

#include <gtest/gtest.h>

#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/proto_geometry.h"
#include "services/sensing/frame_validator.h"

namespace rackscan::sim {
namespace {

TEST(SimFrameConverterTest, WireFramesPassSensingValidationAndKeepTheLocalizationPose) {
  SimulatorOptions options;
  options.seed = 3;
  options.warehouse = WarehousePreset::kSmall;
  auto simulator = Simulator::Create(options);
  ASSERT_TRUE(simulator.ok()) << simulator.status();
  auto frame = (*simulator)->CaptureFrame("agv-1");
  ASSERT_TRUE(frame.ok()) << frame.status();
  FrameConversionOptions conversion;
  conversion.epoch_offset_ns = 1000;
  conversion.image_encoding = v1::IMAGE_ENCODING_PNG;
  auto wire = ToWireFrame(*frame, options, conversion);
  ASSERT_TRUE(wire.ok()) << wire.status();
  const sensing::FrameVerdict verdict = sensing::ValidateFrame(*wire, sensing::FrameLimits());
  EXPECT_TRUE(verdict.accepted) << verdict.reason;
  EXPECT_EQ(wire->vehicle_id(), "agv-1");
  EXPECT_GT(wire->stamp_ns(), 0);
  EXPECT_EQ(wire->camera().width(), 640u);
  EXPECT_EQ(wire->lidars_size(), static_cast<int>(options.lidar.sensors.size()));
  auto cloud = DecodeCloud(wire->cloud());
  ASSERT_TRUE(cloud.ok());
  EXPECT_EQ(cloud->size(), frame->lidar.size());
  auto pose = FromProto(wire->pose().pose());
  ASSERT_TRUE(pose.ok());
  EXPECT_NEAR(pose->translation().x(), frame->localization_pose.x_m, 1e-9);
  EXPECT_NEAR(pose->translation().y(), frame->localization_pose.y_m, 1e-9);
  auto image = DecodeImage(wire->image());
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(cv::norm(*image, frame->image_bgr, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace rackscan::sim
