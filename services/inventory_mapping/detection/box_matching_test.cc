#include "services/inventory_mapping/detection/box_matching.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::detection {
namespace {

Detection Box(float x_min, float y_min, float x_max, float y_max, float confidence = 1.0f) {
  return Detection{x_min, y_min, x_max, y_max, confidence, 0};
}

TEST(BoxIouTest, IsOneForIdenticalBoxesAndZeroForDisjointOnes) {
  EXPECT_DOUBLE_EQ(BoxIou(Box(0, 0, 10, 10), Box(0, 0, 10, 10)), 1.0);
  EXPECT_DOUBLE_EQ(BoxIou(Box(0, 0, 10, 10), Box(10, 0, 20, 10)), 0.0);
  EXPECT_DOUBLE_EQ(BoxIou(Box(0, 0, 10, 10), Box(5, 0, 15, 10)), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(BoxIou(Box(0, 0, 0, 10), Box(0, 0, 0, 10)), 0.0);  // no area
}

TEST(MatchDetectionsTest, CountsTruePositivesFalsePositivesAndMisses) {
  const std::vector<Detection> truth = {Box(0, 0, 10, 10), Box(100, 100, 120, 120), Box(200, 0, 210, 10)};
  const std::vector<Detection> detections = {Box(1, 0, 11, 10, 0.9f), Box(101, 101, 121, 121, 0.8f),
                                             Box(50, 50, 60, 60, 0.7f)};
  const MatchResult result = MatchDetections(detections, truth, {}, 0.5);
  EXPECT_EQ(result.true_positives, 2);
  EXPECT_EQ(result.false_positives, 1);
  EXPECT_EQ(result.false_negatives, 1);
  EXPECT_THAT(result.matched_truth, ::testing::ElementsAre(0, 1, -1));
  EXPECT_DOUBLE_EQ(result.Precision(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(result.Recall(), 2.0 / 3.0);
}

TEST(MatchDetectionsTest, ADuplicateOfAMatchedBoxIsAFalsePositive) {
  const std::vector<Detection> truth = {Box(0, 0, 10, 10)};
  // The lower-confidence box is given first: matching still goes by confidence.
  const std::vector<Detection> detections = {Box(0, 0, 10, 9, 0.6f), Box(0, 0, 10, 10, 0.9f)};
  const MatchResult result = MatchDetections(detections, truth, {}, 0.5);
  EXPECT_EQ(result.true_positives, 1);
  EXPECT_EQ(result.false_positives, 1);
  EXPECT_THAT(result.matched_truth, ::testing::ElementsAre(-1, 0));
}

TEST(MatchDetectionsTest, BelowTheIouThresholdIsNoMatch) {
  const MatchResult result = MatchDetections({Box(5, 0, 15, 10)}, {Box(0, 0, 10, 10)}, {}, 0.5);
  EXPECT_EQ(result.true_positives, 0);
  EXPECT_EQ(result.false_positives, 1);
  EXPECT_EQ(result.false_negatives, 1);
}

TEST(MatchDetectionsTest, DetectionsOnIgnoreRegionsCountAsNeither) {
  const MatchResult result = MatchDetections({Box(50, 50, 60, 60)}, {Box(0, 0, 10, 10)}, {Box(50, 50, 61, 60)}, 0.5);
  EXPECT_EQ(result.false_positives, 0);
  EXPECT_EQ(result.ignored, 1);
  EXPECT_EQ(result.false_negatives, 1);
  EXPECT_DOUBLE_EQ(result.Precision(), 1.0);  // nothing counted
  EXPECT_DOUBLE_EQ(result.Recall(), 0.0);
}

}  // namespace
}  // namespace rackscan::detection
