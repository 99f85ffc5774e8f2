// `rackscan-eval vehicles` as a process: the JSON contract of ../shared/docs/EVAL.md and bad flags.

#include <cmath>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/eval/eval_process.h"

namespace rackscan::vehicle_detection {
namespace {

using ::testing::HasSubstr;

TEST(VehiclesEvalTest, PrintsTheScoresAsOneJsonObjectOnTheLastLine) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const eval::EvalProcessResult run =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario open --scans 30 --json", /*with_stderr=*/false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string last_line = eval::LastLine(run.output);
  const nlohmann::json result = nlohmann::json::parse(last_line, nullptr, /*allow_exceptions=*/false);
  ASSERT_TRUE(result.is_object()) << last_line;
  EXPECT_EQ(result["seed"], 1);
  EXPECT_EQ(result["scans"], 30);
  for (const char* field : {"precision", "recall", "position_rmse_m", "heading_rmse_deg", "velocity_rmse_mps",
                            "ms_per_scan"}) {
    ASSERT_TRUE(result[field].is_number()) << field << " in " << last_line;
  }
  // Ratios are null when nothing was there to find; the near count is a part of the observed count.
  for (const char* field : {"recall_occluded", "recall_near"}) {
    ASSERT_TRUE(result.contains(field)) << field;
    if (!result[field].is_null()) {
      EXPECT_GE(result[field].get<double>(), 0.0) << field;
      EXPECT_LE(result[field].get<double>(), 1.0) << field;
    }
  }
  EXPECT_GT(result["observed_moving_vehicles"].get<int>(), 0);
  EXPECT_LE(result["observed_near"].get<int>(), result["observed_moving_vehicles"].get<int>());
  // The speed bands split the observed vehicles: their counts add up to it, lowest band first.
  ASSERT_TRUE(result["recall_by_speed"].is_array());
  ASSERT_EQ(result["recall_by_speed"].size(), 3u);
  EXPECT_EQ(result["recall_by_speed"][0]["from_mps"], 0.1);  // moving: not parked (below 0.1 m/s)
  EXPECT_TRUE(result["recall_by_speed"][2]["to_mps"].is_null());
  int in_bands = 0;
  for (const nlohmann::json& band : result["recall_by_speed"]) in_bands += band["observed"].get<int>();
  EXPECT_EQ(in_bands, result["observed_moving_vehicles"].get<int>());
}

// --details lists every false positive and every miss; the misses are the observed vehicles not found.
TEST(VehiclesEvalTest, DetailsListEveryMissWithWhatLayNearIt) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const eval::EvalProcessResult run =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario crowded --scans 30 --details --json", /*with_stderr=*/false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json result = nlohmann::json::parse(eval::LastLine(run.output), nullptr, false);
  ASSERT_TRUE(result.is_object());
  ASSERT_TRUE(result["miss_details"].is_array());
  ASSERT_TRUE(result["false_positive_details"].is_array());
  const int found = static_cast<int>(std::lround(result["recall"].get<double>() *
                                                 result["observed_moving_vehicles"].get<int>()));
  EXPECT_EQ(static_cast<int>(result["miss_details"].size()), result["observed_moving_vehicles"].get<int>() - found);
  EXPECT_EQ(static_cast<int>(result["false_positive_details"].size()), result["false_positives"].get<int>());
  for (const nlohmann::json& miss : result["miss_details"]) {
    EXPECT_GE(miss["speed_mps"].get<double>(), 0.1);
    for (const char* field : {"scan", "vehicle_id", "range_m", "points", "fully_occluded", "nearest_detection_m",
                              "nearest_other_vehicle_m"}) {
      EXPECT_TRUE(miss.contains(field)) << field;
    }
  }
  ASSERT_TRUE(result["true_positive_details"].is_array());
  for (const nlohmann::json& match : result["true_positive_details"]) {
    // The centre's error in the truth vehicle's frame is the position error split in two.
    EXPECT_NEAR(std::hypot(match["error_ahead_m"].get<double>(), match["error_left_m"].get<double>()),
                match["position_error_m"].get<double>(), 1e-9);
  }
}

TEST(VehiclesEvalTest, AnUnknownScenarioFails) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const eval::EvalProcessResult run =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario rush-hour --json", /*with_stderr=*/true);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_THAT(run.output, HasSubstr("rush-hour"));
}

TEST(VehiclesEvalTest, TheKeepOutModeIsOneOfLayoutRacksOrNone) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  const eval::EvalProcessResult layout =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario open --scans 3 --keep-out layout --json",
                           /*with_stderr=*/false);
  ASSERT_EQ(layout.exit_code, 0) << layout.output;
  EXPECT_THAT(layout.output, HasSubstr("\"keep_out\":\"layout\""));
  const eval::EvalProcessResult walls =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario open --scans 3 --keep-out walls --json",
                           /*with_stderr=*/true);
  EXPECT_NE(walls.exit_code, 0);
  EXPECT_THAT(walls.output, HasSubstr("--keep-out must be layout, racks or none; got 'walls'"));
}

// Runs the vehicles evaluation with `flags` and expects it to fail with `named` in its message.
void ExpectRefusedNaming(const std::string& flags, const std::string& named) {
  const eval::EvalProcessResult run =
      eval::RunEvalProcess("vehicles", "--seed 1 --scenario open --scans 3 " + flags + " --json", /*with_stderr=*/true);
  EXPECT_NE(run.exit_code, 0) << flags;
  EXPECT_THAT(run.output, HasSubstr(named)) << flags;
}

TEST(VehiclesEvalTest, AModelSizeTheDetectorRefusesFailsNamingTheField) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  ExpectRefusedNaming("--vehicle-length -1", "length_m");
  ExpectRefusedNaming("--vehicle-width wide", "--vehicle-width");
}

TEST(VehiclesEvalTest, AVelocityChangeTheDetectorRefusesFailsNamingTheField) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  ExpectRefusedNaming("--max-velocity-change -1", "motion.max_velocity_change_mps");
  ExpectRefusedNaming("--max-velocity-change fast", "--max-velocity-change");
}

// --detector-seed gives the same world with the detector's other random draws: by default the scenario's seed, so
// naming that seed changes nothing; another seed is echoed, and a negative one is refused.
TEST(VehiclesEvalTest, TheDetectorSeedDefaultsToTheScenariosAndIsEchoed) {
  ASSERT_NE(std::getenv("RACKSCAN_BIN_DIR"), nullptr) << "run through ctest";
  auto run_with = [](const std::string& extra) {
    const eval::EvalProcessResult run = eval::RunEvalProcess(
        "vehicles", "--seed 3 --scenario crowded --scans 20 --json " + extra, /*with_stderr=*/false);
    EXPECT_EQ(run.exit_code, 0) << run.output;
    return nlohmann::json::parse(eval::LastLine(run.output), nullptr, /*allow_exceptions=*/false);
  };
  const nlohmann::json plain = run_with("");
  const nlohmann::json named = run_with("--detector-seed 3");
  const nlohmann::json other = run_with("--detector-seed 7919");
  ASSERT_TRUE(plain.is_object() && named.is_object() && other.is_object());
  EXPECT_EQ(plain["detector_seed"], 3);
  EXPECT_EQ(other["detector_seed"], 7919);
  EXPECT_EQ(other["seed"], 3);
  for (const char* field : {"true_positives", "false_positives", "observed_moving_vehicles"}) {
    EXPECT_EQ(named[field], plain[field]) << field;
  }
  // The world is the scenario's whatever the detector draws; the fits are not (deterministic: both seeds fixed).
  EXPECT_EQ(other["observed_moving_vehicles"], plain["observed_moving_vehicles"]);
  EXPECT_NE(other["position_rmse_m"], plain["position_rmse_m"]);
  ExpectRefusedNaming("--detector-seed -1", "--detector-seed");
}

}  // namespace
}  // namespace rackscan::vehicle_detection
