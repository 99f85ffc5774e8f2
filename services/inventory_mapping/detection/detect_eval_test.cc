// `rackscan-eval detect` as a process: the JSON contract of ../shared/docs/EVAL.md and its failure modes.

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/eval/eval_process.h"

namespace rackscan::detection {
namespace {

using ::testing::HasSubstr;

using eval::EvalProcessResult;

EvalProcessResult RunEval(const std::string& arguments, bool with_stderr) {
  return eval::RunEvalProcess("detect", arguments, with_stderr);
}

// The JSON object on the last line of `output` (discarded, i.e. not an object, when it does not parse).
nlohmann::json LastJsonLine(const std::string& output) {
  return nlohmann::json::parse(eval::LastLine(output), nullptr, /*allow_exceptions=*/false);
}

std::string YoloFastestOnKitti() {
  const std::string data = std::getenv("RACKSCAN_SHARED_DATA_DIR") ? std::getenv("RACKSCAN_SHARED_DATA_DIR") : "";
  const std::string model = data + "/models/yolo-fastest-1.1-coco/yolo-fastest-1.1";
  return "--detector yolo:" + model + ".cfg:" + model + ".weights --image " + data +
         "/kitti_image/002155.png --kitti-label " + data + "/kitti_image/002155.txt";
}

TEST(DetectEvalTest, PrintsPrecisionRecallAndTimingAsOneJsonObjectOnTheLastLine) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const EvalProcessResult run = RunEval(YoloFastestOnKitti() + " --repeat 1 --json", /*with_stderr=*/false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json result = LastJsonLine(run.output);
  ASSERT_TRUE(result.is_object()) << run.output;
  EXPECT_EQ(result["labels"], 13);
  EXPECT_EQ(result["true_positives"], 4);  // the same figure as yolo_detector_kitti_test
  EXPECT_NEAR(result["recall"].get<double>(), 4.0 / 13.0, 1e-9);
  EXPECT_GT(result["precision"].get<double>(), 0.0);
  EXPECT_GT(result["ms_per_frame"].get<double>(), 0.0);
  ASSERT_TRUE(result["detections"].is_array());
  EXPECT_EQ(result["detections"].size(), result["true_positives"].get<size_t>() +
                                             result["false_positives"].get<size_t>() +
                                             result["ignored_detections"].get<size_t>());
}

// The figures are pinned to what the run measured (2026-12-25: 17 of 31 boxes found, 10 false positives): the
// simulator's frames come from the seed and the builtin detector's weights are fixed, so a change to the
// simulator, the detector or the scoring that moves them must update them here consciously. The detector's
// counts may move by one box, no more, between CPUs whose floating point differs in the last bits.
TEST(DetectEvalTest, ScoresTheBuiltinDetectorOnFreshSimulatorFrames) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const EvalProcessResult run = RunEval("--detector builtin --seed 3 --frames 2 --json", /*with_stderr=*/false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json result = LastJsonLine(run.output);
  ASSERT_TRUE(result.is_object()) << run.output;
  EXPECT_EQ(result["seed"], 3);
  EXPECT_EQ(result["frames"], 2);
  EXPECT_EQ(result["truth_boxes"], 31);  // the simulator's alone
  constexpr int kOneBox = 1;
  EXPECT_NEAR(result["true_positives"].get<int>(), 17, kOneBox);
  EXPECT_NEAR(result["false_positives"].get<int>(), 10, kOneBox);
  EXPECT_NEAR(result["false_negatives"].get<int>(), 14, kOneBox);
  EXPECT_NEAR(result["ignored_detections"].get<int>(), 3, kOneBox);
  EXPECT_NEAR(result["precision"].get<double>(), 17.0 / 27.0, 1.0 / 27.0);
  EXPECT_NEAR(result["recall"].get<double>(), 17.0 / 31.0, 1.0 / 31.0);
  EXPECT_GT(result["ms_per_frame"].get<double>(), 0.0);
}

TEST(DetectEvalTest, TheBuiltinBackendNeedsASeedAndFrames) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const EvalProcessResult run = RunEval("--detector builtin --json", /*with_stderr=*/true);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--seed"));
}

// The oracle is scored on simulator frames from their truth: with no misses, no false positives and no jitter it
// is perfect, and a miss rate of 0.5 halves its recall (about) without costing precision.
TEST(DetectEvalTest, ScoresTheOracleAtTheQualityItIsConfiguredFor) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const EvalProcessResult perfect =
      RunEval("--detector oracle:miss=0,fp=0,jitter=0 --seed 17 --frames 4 --json", /*with_stderr=*/false);
  ASSERT_EQ(perfect.exit_code, 0) << perfect.output;
  const nlohmann::json p = LastJsonLine(perfect.output);
  ASSERT_TRUE(p.is_object()) << perfect.output;
  ASSERT_GT(p["truth_boxes"].get<int>(), 20);
  EXPECT_EQ(p["precision"].get<double>(), 1.0);
  EXPECT_EQ(p["recall"].get<double>(), 1.0);
  EXPECT_FALSE(p.contains("confidence_threshold"));
  const EvalProcessResult half =
      RunEval("--detector oracle:miss=0.5,fp=0,jitter=0,seed=3 --seed 17 --frames 4 --json", /*with_stderr=*/false);
  ASSERT_EQ(half.exit_code, 0) << half.output;
  const nlohmann::json h = LastJsonLine(half.output);
  ASSERT_TRUE(h.is_object()) << half.output;
  EXPECT_EQ(h["precision"].get<double>(), 1.0);
  EXPECT_GT(h["recall"].get<double>(), 0.3);
  EXPECT_LT(h["recall"].get<double>(), 0.7);
  const EvalProcessResult thresholds =
      RunEval("--detector oracle --seed 17 --frames 1 --conf 0.5", /*with_stderr=*/true);
  EXPECT_EQ(thresholds.exit_code, 1);
  EXPECT_THAT(thresholds.output, HasSubstr("the oracle has none"));
  const EvalProcessResult bad_key = RunEval("--detector oracle:mis=0.1 --seed 17 --frames 1", /*with_stderr=*/true);
  EXPECT_EQ(bad_key.exit_code, 1);
  EXPECT_THAT(bad_key.output, HasSubstr("unknown oracle option 'mis'"));
}

TEST(DetectEvalTest, UnknownDetectorsAndFlagsFail) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const EvalProcessResult unknown = RunEval("--detector ssd:model.onnx", /*with_stderr=*/true);
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_THAT(unknown.output, HasSubstr("known backends: yolo"));
  const EvalProcessResult typo = RunEval(YoloFastestOnKitti() + " --repaet 3", /*with_stderr=*/true);
  EXPECT_EQ(typo.exit_code, 1);
  EXPECT_THAT(typo.output, HasSubstr("--repaet"));
}

}  // namespace
}  // namespace rackscan::detection
