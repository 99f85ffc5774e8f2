#include "services/inventory_mapping/detection/builtin/builtin_detector.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/inventory_mapping/detection/box_matching.h"
#include "services/inventory_mapping/detection/builtin/sim_frames.h"
#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection {
namespace {

using ::testing::HasSubstr;

// Floors below what the shipped model measures on these 4 fresh frames (P 0.635, R 0.618: TP 47, FP 27,
// FN 29; README.md, Performance): a wrong decode, a weights mix-up or a regressed retraining fails them.
constexpr double kMinRecall = 0.55;
constexpr double kMinPrecision = 0.55;
constexpr uint64_t kFreshSeed = 17;  // scoring seeds are 1..999; training used >= 1000
constexpr int kFreshFrames = 4;

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("builtin_detector_test_" + name)).string();
}

TEST(BuiltinDetectorTest, LoadsTheShippedWeights) {
  absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(BuiltinDetectorOptions{});
  ASSERT_TRUE(detector.ok()) << detector.status();
  EXPECT_THAT((*detector)->Name(), HasSubstr("builtin"));
  EXPECT_TRUE(std::filesystem::exists(DefaultBuiltinWeightsPath()));
}

TEST(BuiltinDetectorTest, TheFactoryCreatesItByName) {
  absl::StatusOr<DetectorOptions> options = ParseDetectorSpec("builtin");
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->backend, "builtin");
  absl::StatusOr<std::unique_ptr<BoxDetector>> detector = CreateDetector(*options);
  ASSERT_TRUE(detector.ok()) << detector.status();
  absl::StatusOr<DetectorOptions> other = ParseDetectorSpec("builtin:/models/other.rsbd");
  ASSERT_TRUE(other.ok()) << other.status();
  EXPECT_EQ(other->builtin.weights_path, "/models/other.rsbd");
  EXPECT_FALSE(ParseDetectorSpec("builtin:a:b").ok());
}

TEST(BuiltinDetectorTest, FindsSomeVisibleBoxesOnFreshSimulatorFrames) {
  builtin::SimFrameOptions frame_options;
  frame_options.seed = kFreshSeed;
  absl::StatusOr<std::vector<builtin::LabelledFrame>> frames = builtin::RenderLabelledFrames(frame_options, kFreshFrames);
  ASSERT_TRUE(frames.ok()) << frames.status();
  absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(BuiltinDetectorOptions{});
  ASSERT_TRUE(detector.ok()) << detector.status();
  MatchResult total;
  size_t truth = 0;
  for (const builtin::LabelledFrame& frame : *frames) {
    absl::StatusOr<std::vector<Detection>> detections = (*detector)->Detect(frame.bgr);
    ASSERT_TRUE(detections.ok()) << detections.status();
    for (size_t i = 1; i < detections->size(); ++i) {
      EXPECT_GE((*detections)[i - 1].confidence, (*detections)[i].confidence);
    }
    for (const Detection& d : *detections) {
      EXPECT_GE(d.x_min, 0.0f);
      EXPECT_LE(d.x_max, static_cast<float>(frame.bgr.cols));
      EXPECT_LT(d.x_min, d.x_max);
      EXPECT_LT(d.y_min, d.y_max);
    }
    const MatchResult m = MatchDetections(*detections, frame.truth, frame.ignore, 0.5);
    total.true_positives += m.true_positives;
    total.false_positives += m.false_positives;
    total.false_negatives += m.false_negatives;
    truth += frame.truth.size();
  }
  ASSERT_GT(truth, 0u);
  EXPECT_GE(total.Recall(), kMinRecall) << "TP " << total.true_positives << " FN " << total.false_negatives;
  EXPECT_GE(total.Precision(), kMinPrecision) << "TP " << total.true_positives << " FP " << total.false_positives;
}

TEST(BuiltinDetectorTest, AMissingWeightsFileIsNotFound) {
  BuiltinDetectorOptions options;
  options.weights_path = TempPath("does_not_exist.rsbd");
  absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(options);
  ASSERT_FALSE(detector.ok());
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(detector.status().message(), HasSubstr("does_not_exist.rsbd"));
}

TEST(BuiltinDetectorTest, MalformedWeightsFilesAreInvalidArgument) {
  std::ifstream shipped(DefaultBuiltinWeightsPath(), std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(shipped)), std::istreambuf_iterator<char>());
  ASSERT_GT(good.size(), 100u);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"garbage", "this is not a weights file"},
      {"empty", ""},
      {"truncated", good.substr(0, good.size() / 2)},
      {"trailing", good + "extra"},
  };
  for (const auto& [name, content] : cases) {
    const std::string path = TempPath(name + ".rsbd");
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out << content;
    }
    BuiltinDetectorOptions options;
    options.weights_path = path;
    absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(options);
    ASSERT_FALSE(detector.ok()) << name;
    EXPECT_EQ(detector.status().code(), absl::StatusCode::kInvalidArgument) << name;
    EXPECT_THAT(detector.status().message(), HasSubstr("not a valid builtin detector weights file")) << name;
    std::remove(path.c_str());
  }
}

TEST(BuiltinDetectorTest, ImagesOfTheWrongTypeAreInvalidArgument) {
  absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(BuiltinDetectorOptions{});
  ASSERT_TRUE(detector.ok()) << detector.status();
  for (const cv::Mat& image : {cv::Mat(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)),
                               cv::Mat(480, 640, CV_32FC3, cv::Scalar(0, 0, 0)),
                               cv::Mat(480, 640, CV_8UC4, cv::Scalar(0, 0, 0, 0))}) {
    absl::StatusOr<std::vector<Detection>> detections = (*detector)->Detect(image);
    ASSERT_FALSE(detections.ok());
    EXPECT_EQ(detections.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(BuiltinDetectorTest, BadOptionsAreInvalidArgument) {
  BuiltinDetectorOptions options;
  options.confidence_threshold = 1.5f;
  EXPECT_EQ(BuiltinDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = BuiltinDetectorOptions{};
  options.max_detections = 0;
  EXPECT_EQ(BuiltinDetector::Create(options).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::detection
