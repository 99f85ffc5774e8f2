// `rackscan-eval inventory` in short form, as a process: the JSON contract of ../shared/docs/EVAL.md, the
// face size test of the map creator measured against the paper's single plane fit on the same frames, and
// the failure modes of bad flags.

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/testing/temp_dir.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/eval/eval_process.h"

namespace rackscan::inventory {
namespace {

// The first 70 simulated seconds of the route on seed 101 (a seed no default was tuned on).
constexpr char kShortRun[] = "--seed 101 --warehouse small --agvs 1 --detector oracle --nav route --frames 700 --json";

using eval::EvalProcessResult;

EvalProcessResult RunEval(const std::string& arguments, bool with_stderr) {
  return eval::RunEvalProcess("inventory", arguments, with_stderr);
}

nlohmann::json RunJson(const std::string& arguments) {
  const EvalProcessResult run = RunEval(arguments, false);
  EXPECT_EQ(run.exit_code, 0) << arguments;
  return nlohmann::json::parse(run.output, nullptr, false);
}

// Measured when written: the paper's single fit P 0.913 / R 0.600 / 21 false uncertain areas; with the face
// size test and refitting P 0.938 / R 0.643 / 7.
TEST(InventoryEvalTest, FaceSizeTestRaisesPrecisionWithoutLosingRecall) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "ctest sets RACKSCAN_BIN_DIR";
  const rackscan::testing::ScopedTempDir dir("inventory_eval_test");
  const std::string map_dump = dir.File("map.json");
  const std::string tracks_csv = dir.File("tracks.csv");
  const nlohmann::json with_test =
      RunJson(std::string(kShortRun) + " --map-out " + map_dump + " --tracks-out " + tracks_csv);
  const nlohmann::json single_fit = RunJson(std::string(kShortRun) + " --min-face-size 0.001 --plane-fit-attempts 1");
  ASSERT_TRUE(with_test.is_object() && single_fit.is_object());
  for (const char* field : {"ground_truth_boxes", "counted", "precision", "recall", "double_counts", "uncertain_true",
                            "uncertain_false", "detector_alone_precision", "detector_alone_recall",
                            "mean_position_error_m", "frames", "ms_per_frame_map", "seed"}) {
    EXPECT_TRUE(with_test.contains(field)) << field;
  }
  EXPECT_EQ(with_test["frames"], 700);
  EXPECT_EQ(with_test["detector_alone_recall"], single_fit["detector_alone_recall"]) << "not the same frames";
  EXPECT_GT(with_test["precision"].get<double>(), single_fit["precision"].get<double>());
  EXPECT_GE(with_test["recall"].get<double>(), single_fit["recall"].get<double>());
  EXPECT_LE(with_test["uncertain_false"].get<int>(), single_fit["uncertain_false"].get<int>());
  EXPECT_GT(with_test["track_outcomes"].value("skipped_face_too_small", 0), 0);

  // The dump says, per truth box, what became of the tracks on it: every counted box had tracks that reached
  // the map (added or merged), none was counted without any.
  std::ifstream dump_file(map_dump);
  const nlohmann::json dump = nlohmann::json::parse(dump_file, nullptr, false);
  ASSERT_TRUE(dump.is_object());
  int matched_with_tracks_in_the_map = 0;
  int matched = 0;
  for (const nlohmann::json& truth : dump["truth"]) {
    if (!truth["matched"].get<bool>()) continue;
    ++matched;
    if (truth.contains("track_outcomes") && truth["track_outcomes"].value("added_certain", 0) +
                                                    truth["track_outcomes"].value("merged", 0) > 0) {
      ++matched_with_tracks_in_the_map;
    }
  }
  EXPECT_GT(matched, 0);
  EXPECT_EQ(matched_with_tracks_in_the_map, matched);

  // The track log has one line per track the map saw, as many as the outcomes count.
  std::ifstream tracks_file(tracks_csv);
  std::string line;
  ASSERT_TRUE(std::getline(tracks_file, line));
  EXPECT_THAT(line, ::testing::StartsWith("frame,vehicle,track,truth_box,truth_top_m,outcome,uncertainty,inliers,"));
  EXPECT_THAT(line, ::testing::EndsWith(",object_id"));
  int64_t track_lines = 0;
  int64_t lines_into_an_object = 0;  // the last column is the map object the track went into, 0 when skipped
  while (std::getline(tracks_file, line)) {
    ++track_lines;
    if (line.substr(line.rfind(',') + 1) != "0") ++lines_into_an_object;
  }
  EXPECT_GT(lines_into_an_object, 0);
  EXPECT_LT(lines_into_an_object, track_lines) << "some tracks are skipped (face_too_small above)";
  int64_t outcomes = 0;
  for (const auto& [outcome, count] : with_test["track_outcomes"].items()) outcomes += count.get<int64_t>();
  EXPECT_GT(track_lines, 0);
  EXPECT_EQ(track_lines, outcomes);
}

TEST(InventoryEvalTest, BadFlagsExitWithTwoAndSayWhy) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "ctest sets RACKSCAN_BIN_DIR";
  const EvalProcessResult bad_face = RunEval("--frames 5 --min-face-size -1 --json", true);
  EXPECT_EQ(bad_face.exit_code, 2);
  EXPECT_THAT(bad_face.output, ::testing::HasSubstr("min_face_size_m"));
  const EvalProcessResult bad_agvs = RunEval("--frames 5 --agvs 0 --json", true);
  EXPECT_EQ(bad_agvs.exit_code, 2);
  EXPECT_THAT(bad_agvs.output, ::testing::HasSubstr("--agvs"));
  const EvalProcessResult bad_nav = RunEval("--frames 5 --nav rl --json", true);
  EXPECT_EQ(bad_nav.exit_code, 2);
  EXPECT_THAT(bad_nav.output, ::testing::HasSubstr("--nav must be route or explore"));
  const EvalProcessResult bad_policy = RunEval("--frames 5 --nav explore --policy teleport --json", true);
  EXPECT_EQ(bad_policy.exit_code, 2);
  EXPECT_THAT(bad_policy.output, ::testing::HasSubstr("--policy must be rl, frontier or random"));
  const EvalProcessResult bad_points = RunEval("--frames 5 --track-cloud voxels --json", true);
  EXPECT_EQ(bad_points.exit_code, 2);
  EXPECT_THAT(bad_points.output, ::testing::HasSubstr("--track-cloud must be pixels or returns"));
  const EvalProcessResult bad_min_points = RunEval("--frames 5 --min-points 1 --json", true);
  EXPECT_EQ(bad_min_points.exit_code, 2);
  EXPECT_THAT(bad_min_points.output, ::testing::HasSubstr("min_points"));
  const EvalProcessResult bad_sor = RunEval("--frames 5 --sor-stddev-multiplier 0 --json", true);
  EXPECT_EQ(bad_sor.exit_code, 2);
  EXPECT_THAT(bad_sor.output, ::testing::HasSubstr("sor_stddev_multiplier"));
}

// Counting while the exploration policy drives (the navigation controller in the loop): 20 simulated seconds.
// The figures are pinned to what the run measured (2026-12-25: of the 27 boxes the AGV saw, 11 counted, 10 of
// them true, no double count): the warehouse, the route the policy takes and the oracle's misses, false
// positives and jitter all come from seed 101, so a change to the simulator, navigation or the pipeline that
// moves them must update them here consciously. The map's counts may move by one box, no more, between CPUs
// whose floating point differs in the last bits.
TEST(InventoryEvalTest, ExplorationDrivesTheAgvWhileItCounts) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "ctest sets RACKSCAN_BIN_DIR";
  const nlohmann::json run = RunJson("--seed 101 --warehouse small --detector oracle --nav explore --seconds 20 --json");
  ASSERT_TRUE(run.is_object());
  EXPECT_EQ(run["nav"], "explore");
  EXPECT_EQ(run["frames"], 200);
  EXPECT_EQ(run["ground_truth_boxes"], 86);
  constexpr int kOneBox = 1;
  EXPECT_NEAR(run["boxes_seen"].get<int>(), 27, kOneBox);
  EXPECT_NEAR(run["counted"].get<int>(), 11, kOneBox);
  EXPECT_NEAR(run["true_positives"].get<int>(), 10, kOneBox);
  EXPECT_NEAR(run["false_positives"].get<int>(), 1, kOneBox);
  EXPECT_LE(run["double_counts"].get<int>(), kOneBox);
  EXPECT_NEAR(run["uncertain_true"].get<int>(), 5, kOneBox);
  EXPECT_NEAR(run["uncertain_false"].get<int>(), 2, kOneBox);
  EXPECT_NEAR(run["precision"].get<double>(), 10.0 / 11.0, 1.0 / 11.0);
  EXPECT_NEAR(run["recall"].get<double>(), 10.0 / 27.0, 1.0 / 27.0);
  EXPECT_NEAR(run["mean_position_error_m"].get<double>(), 0.1176, 0.02);
  // The oracle detector alone is the simulator's truth with seeded noise.
  EXPECT_NEAR(run["detector_alone_precision"].get<double>(), 0.9761227970437749, 1e-9);
  EXPECT_NEAR(run["detector_alone_recall"].get<double>(), 0.8928757150286012, 1e-9);
}

}  // namespace
}  // namespace rackscan::inventory
