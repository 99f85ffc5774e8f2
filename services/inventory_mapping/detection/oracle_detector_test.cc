#include "services/inventory_mapping/detection/oracle_detector.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan::detection {
namespace {

using ::testing::HasSubstr;

std::vector<TruthBox> Boxes(int n) {
  std::vector<TruthBox> boxes;
  for (int i = 0; i < n; ++i) {
    TruthBox t;
    t.box = Detection{10.0f * i, 10.0f, 10.0f * i + 8.0f, 30.0f, 0.0f, 0};
    boxes.push_back(t);
  }
  return boxes;
}

TEST(OracleDetectorTest, PerfectOracleReturnsTheTruth) {
  OracleOptions options;
  options.miss_rate = 0;
  options.false_positives_per_frame = 0;
  options.jitter_px = 0;
  OracleDetector oracle(options);
  const auto detections = oracle.Detect(Boxes(5), 640, 480);
  ASSERT_EQ(detections.size(), 5u);
  for (const Detection& d : detections) {
    EXPECT_GT(d.confidence, 0.0f);
    EXPECT_FLOAT_EQ(d.y_min, 10.0f);
  }
}

TEST(OracleDetectorTest, MissRateAndFalsePositivesMatchTheirSettingsOnAverage) {
  OracleOptions options;
  options.miss_rate = 0.25;
  options.false_positives_per_frame = 0.5;
  options.seed = 11;
  OracleDetector oracle(options);
  int detections = 0;
  constexpr int kFrames = 2000;
  for (int frame = 0; frame < kFrames; ++frame) detections += oracle.Detect(Boxes(4), 640, 480).size();
  // Expected per frame: 4 x 0.75 + 0.5 = 3.5.
  EXPECT_NEAR(static_cast<double>(detections) / kFrames, 3.5, 0.1);
}

TEST(OracleDetectorTest, BarelyVisibleBoxesAreNeverDetected) {
  OracleOptions options;
  options.miss_rate = 0;
  options.false_positives_per_frame = 0;
  OracleDetector oracle(options);
  std::vector<TruthBox> boxes = Boxes(3);
  for (TruthBox& box : boxes) box.visible_fraction = 0.1;
  EXPECT_TRUE(oracle.Detect(boxes, 640, 480).empty());
}

TEST(OracleDetectorTest, ParsesSpecsAndNamesBadKeys) {
  auto options = ParseOracleSpec("oracle:miss=0.2,fp=1,jitter=3,conf=0.7,conf_sd=0.1");
  ASSERT_TRUE(options.ok());
  EXPECT_DOUBLE_EQ(options->miss_rate, 0.2);
  EXPECT_DOUBLE_EQ(options->false_positives_per_frame, 1.0);
  EXPECT_TRUE(ParseOracleSpec("oracle").ok());
  EXPECT_THAT(ParseOracleSpec("oracle:mis=0.2").status().message(), HasSubstr("mis"));
  EXPECT_FALSE(ParseOracleSpec("oracle:miss=2").ok());
  EXPECT_FALSE(ParseOracleSpec("oracle:miss").ok());
}

}  // namespace
}  // namespace rackscan::detection
