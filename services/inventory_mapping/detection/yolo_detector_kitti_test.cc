// The yolo backend on real data: yolo-fastest-1.1 (COCO, Darknet cfg + weights) on KITTI image 002155,
// scored against its label_2 file (12 Car, 1 Van, 2 DontCare) at IoU 0.5. The floors below are what was
// measured (README.md, Performance) minus a margin of about one box, so a decoding or mapping error fails.

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "common/testing/temp_dir.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/inventory_mapping/detection/box_matching.h"
#include "services/inventory_mapping/detection/kitti_label.h"
#include "services/inventory_mapping/detection/yolo_detector.h"

namespace rackscan::detection {
namespace {

using ::testing::HasSubstr;

constexpr double kMatchIou = 0.5;
// COCO class ids of the model: car and truck (KITTI's Car and Van).
constexpr int kCocoCar = 2;
constexpr int kCocoTruck = 7;

std::string DataDir() {
  const char* dir = std::getenv("RACKSCAN_SHARED_DATA_DIR");
  return dir != nullptr ? dir : "";
}

std::string ModelDir() { return DataDir() + "/models/yolo-fastest-1.1-coco"; }

YoloDetectorOptions YoloFastestOptions() {
  YoloDetectorOptions options;
  options.config_path = ModelDir() + "/yolo-fastest-1.1.cfg";
  options.model_path = ModelDir() + "/yolo-fastest-1.1.weights";
  options.class_ids_to_keep = {kCocoCar, kCocoTruck};
  return options;
}

class YoloKittiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(DataDir().empty()) << "RACKSCAN_SHARED_DATA_DIR is not set (run through ctest)";
    image_ = cv::imread(DataDir() + "/kitti_image/002155.png", cv::IMREAD_COLOR);
    ASSERT_FALSE(image_.empty());
    absl::StatusOr<std::vector<KittiObject>> labels = ReadKittiLabels(DataDir() + "/kitti_image/002155.txt");
    ASSERT_TRUE(labels.ok()) << labels.status();
    for (const KittiObject& object : *labels) {
      if (object.type == "Car" || object.type == "Van") truth_.push_back(object.box);
      if (object.type == "DontCare") ignore_.push_back(object.box);
    }
    ASSERT_EQ(truth_.size(), 13u);
  }

  // Runs the detector and matches its boxes against the labels.
  MatchResult Score(const YoloDetectorOptions& options, std::vector<Detection>* detections) {
    absl::StatusOr<std::unique_ptr<YoloDetector>> detector = YoloDetector::Create(options);
    EXPECT_TRUE(detector.ok()) << detector.status();
    if (!detector.ok()) return MatchResult{};
    absl::StatusOr<std::vector<Detection>> result = (*detector)->Detect(image_);
    EXPECT_TRUE(result.ok()) << result.status();
    if (!result.ok()) return MatchResult{};
    *detections = *result;
    const MatchResult match = MatchDetections(*detections, truth_, ignore_, kMatchIou);
    std::cerr << (*detector)->Name() << ": precision " << match.Precision() << " recall " << match.Recall() << " (TP "
              << match.true_positives << ", FP " << match.false_positives << ", FN " << match.false_negatives << ")\n";
    return match;
  }

  // Whether label `index` (in truth_ order) was matched.
  static bool Found(const MatchResult& match, int index) {
    return std::find(match.matched_truth.begin(), match.matched_truth.end(), index) != match.matched_truth.end();
  }

  cv::Mat image_;
  std::vector<Detection> truth_;
  std::vector<Detection> ignore_;
};

TEST_F(YoloKittiTest, FindsTheNearCarsAtTheModelsOwnInputSize) {
  std::vector<Detection> detections;
  const MatchResult match = Score(YoloFastestOptions(), &detections);
  // Label 0: the red car ahead (587-667 x 175-251); label 1: the parked red van (788-1038 x 136-302).
  EXPECT_TRUE(Found(match, 0));
  EXPECT_TRUE(Found(match, 1));
  EXPECT_GE(match.Recall(), 0.23);    // measured 4 / 13 = 0.31
  EXPECT_GE(match.Precision(), 0.2);  // measured 4 / 14 = 0.29
  for (const Detection& d : detections) {
    EXPECT_TRUE(d.class_id == kCocoCar || d.class_id == kCocoTruck) << d.class_id;
    EXPECT_GE(d.x_min, 0.0f);
    EXPECT_LE(d.x_max, static_cast<float>(image_.cols));
    EXPECT_GE(d.y_min, 0.0f);
    EXPECT_LE(d.y_max, static_cast<float>(image_.rows));
  }
}

TEST_F(YoloKittiTest, AWideInputWithTheImagesAspectFindsTheSmallerCarsToo) {
  YoloDetectorOptions options = YoloFastestOptions();
  options.input_width_px = 960;
  options.input_height_px = 288;
  std::vector<Detection> detections;
  const MatchResult match = Score(options, &detections);
  EXPECT_TRUE(Found(match, 0));
  EXPECT_TRUE(Found(match, 1));
  EXPECT_GE(match.Recall(), 0.46);    // measured 7 / 13 = 0.54
  EXPECT_GE(match.Precision(), 0.3);  // measured 7 / 19 = 0.37
}

TEST_F(YoloKittiTest, DarknetModelsAreStretchedUnlessTheCfgAsksForALetterbox) {
  absl::StatusOr<std::unique_ptr<YoloDetector>> detector = YoloDetector::Create(YoloFastestOptions());
  ASSERT_TRUE(detector.ok()) << detector.status();
  EXPECT_EQ((*detector)->layout(), YoloOutputLayout::kDarknet);
  EXPECT_FALSE((*detector)->letterbox());
  EXPECT_EQ((*detector)->input_width_px(), 320);
  EXPECT_EQ((*detector)->input_height_px(), 320);
}

TEST_F(YoloKittiTest, TruncatedWeightsAndBrokenCfgsAreRejected) {
  const rackscan::testing::ScopedTempDir dir("yolo_detector_kitti_test");
  // OpenCV itself loads a truncated weights file silently; the detector checks its size.
  {
    std::ifstream in(ModelDir() + "/yolo-fastest-1.1.weights", std::ios::binary);
    std::vector<char> head(100000);
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    std::ofstream(dir.File("truncated.weights"), std::ios::binary).write(head.data(), in.gcount());
  }
  YoloDetectorOptions truncated = YoloFastestOptions();
  truncated.model_path = dir.File("truncated.weights");
  absl::StatusOr<std::unique_ptr<YoloDetector>> detector = YoloDetector::Create(truncated);
  ASSERT_FALSE(detector.ok());
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(detector.status().message(), HasSubstr("truncated"));

  std::ofstream(dir.File("broken.cfg")) << "[net]\nwidth=320\nheight=320\nchannels=3\n\n[no_such_layer]\nsize=3\n";
  YoloDetectorOptions broken = YoloFastestOptions();
  broken.config_path = dir.File("broken.cfg");
  detector = YoloDetector::Create(broken);
  ASSERT_FALSE(detector.ok());
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(detector.status().message(), HasSubstr("no_such_layer"));

  std::ofstream(dir.File("sizeless.cfg")) << "[net]\nchannels=3\n";
  YoloDetectorOptions sizeless = YoloFastestOptions();
  sizeless.config_path = dir.File("sizeless.cfg");
  detector = YoloDetector::Create(sizeless);
  ASSERT_FALSE(detector.ok());
  EXPECT_THAT(detector.status().message(), HasSubstr("width= and height="));

  YoloDetectorOptions missing = YoloFastestOptions();
  missing.config_path = dir.File("no_such.cfg");
  EXPECT_EQ(YoloDetector::Create(missing).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace rackscan::detection
