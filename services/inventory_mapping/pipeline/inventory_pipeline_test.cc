#include "services/inventory_mapping/pipeline/inventory_pipeline.h"

#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace rackscan::inventory {
namespace {

PipelineFrame Frame(int64_t stamp_ns) {
  PipelineFrame frame;
  frame.vehicle_id = "agv-1";
  frame.stamp_ns = stamp_ns;
  frame.bgr = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));  // the default camera model's size
  return frame;
}

std::unique_ptr<InventoryPipeline> MakePipeline() {
  PipelineOptions options;
  options.map.tracking_threshold = 0.3;
  absl::StatusOr<std::unique_ptr<InventoryPipeline>> pipeline = InventoryPipeline::Create(options, nullptr);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  return std::move(*pipeline);
}

const std::vector<detection::Detection> kOneBox = {{200.0f, 150.0f, 300.0f, 250.0f, 0.9f, 0}};

// An image of another size than the camera model's, a pose that is no rigid transform and a frame not after
// its vehicle's previous one are refused, and a refused frame leaves no trace: the tracker of a pipeline that
// saw it gives the same tracks afterwards as one that never did (until 2026-12-25 a track born in a refused
// frame was confirmed by the next one).
TEST(InventoryPipelineTest, RefusedFramesChangeNothing) {
  std::unique_ptr<InventoryPipeline> refused = MakePipeline();
  std::unique_ptr<InventoryPipeline> clean = MakePipeline();
  ASSERT_TRUE(refused->Process(Frame(1000), &kOneBox).ok());
  ASSERT_TRUE(clean->Process(Frame(1000), &kOneBox).ok());

  PipelineFrame small = Frame(2000);
  small.bgr = cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_EQ(refused->Process(small, &kOneBox).status().code(), absl::StatusCode::kInvalidArgument);
  PipelineFrame lost = Frame(2000);
  lost.world_from_vehicle.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(refused->Process(lost, &kOneBox).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(refused->Process(Frame(500), &kOneBox).status().code(), absl::StatusCode::kInvalidArgument)
      << "an older frame of the same vehicle";

  absl::StatusOr<PipelineResult> after_refusals = refused->Process(Frame(3000), &kOneBox);
  absl::StatusOr<PipelineResult> without = clean->Process(Frame(3000), &kOneBox);
  ASSERT_TRUE(after_refusals.ok()) << after_refusals.status();
  ASSERT_TRUE(without.ok()) << without.status();
  ASSERT_EQ(after_refusals->tracks.size(), without->tracks.size());
  for (size_t i = 0; i < without->tracks.size(); ++i) {
    EXPECT_EQ(after_refusals->tracks[i].id, without->tracks[i].id);
    EXPECT_EQ(after_refusals->tracks[i].start_frame, without->tracks[i].start_frame);
  }
}

// Sensing admits a frame stamped more than a minute before its vehicle's last as the vehicle's clock starting
// again; the pipeline goes on from it (until 2026-12-25 it refused every later frame of that vehicle).
TEST(InventoryPipelineTest, AClockRestartIsMappedFromTheNewStamp) {
  std::unique_ptr<InventoryPipeline> pipeline = MakePipeline();
  constexpr int64_t kSecondNs = 1000000000;
  ASSERT_TRUE(pipeline->Process(Frame(200 * kSecondNs), &kOneBox).ok());
  EXPECT_EQ(pipeline->Process(Frame(141 * kSecondNs), &kOneBox).status().code(),
            absl::StatusCode::kInvalidArgument)
      << "59 s back is a late frame";
  ASSERT_TRUE(pipeline->Process(Frame(5 * kSecondNs), &kOneBox).ok()) << "195 s back is a restarted clock";
  EXPECT_FALSE(pipeline->Process(Frame(5 * kSecondNs), &kOneBox).ok()) << "the new stamps must increase";
  EXPECT_TRUE(pipeline->Process(Frame(6 * kSecondNs), &kOneBox).ok());
}

// A trajectory sample goes into a batch when the vehicle has moved 0.25 m or turned 0.1 rad, or a second has
// passed: not one per frame.
TEST(InventoryPipelineTest, BatchesCarryATrajectorySampleOnlyWhenTheVehicleMovedOrASecondPassed) {
  std::unique_ptr<InventoryPipeline> pipeline = MakePipeline();
  constexpr int64_t kMillisecondNs = 1000000;
  const auto poses_in_batch = [&pipeline](PipelineFrame frame) -> int {
    absl::StatusOr<PipelineResult> result = pipeline->Process(frame, &kOneBox);
    EXPECT_TRUE(result.ok()) << result.status();
    return result.ok() ? static_cast<int>(pipeline->ToBatch(result->update, frame).poses.size()) : -1;
  };
  EXPECT_EQ(poses_in_batch(Frame(1000 * kMillisecondNs)), 1);
  EXPECT_EQ(poses_in_batch(Frame(1100 * kMillisecondNs)), 0) << "standing, 0.1 s later";
  PipelineFrame moved = Frame(1200 * kMillisecondNs);
  moved.world_from_vehicle.translation().x() = 0.3;
  EXPECT_EQ(poses_in_batch(moved), 1);
  PipelineFrame turned = Frame(1300 * kMillisecondNs);
  turned.world_from_vehicle.translation().x() = 0.3;
  turned.world_from_vehicle.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_EQ(poses_in_batch(turned), 1);
  PipelineFrame later = turned;
  later.stamp_ns = 1400 * kMillisecondNs;
  EXPECT_EQ(poses_in_batch(later), 0);
  later.stamp_ns = 2400 * kMillisecondNs;
  EXPECT_EQ(poses_in_batch(later), 1) << "a second after the last sample";
}

}  // namespace
}  // namespace rackscan::inventory
