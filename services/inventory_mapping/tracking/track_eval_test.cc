// Runs `rackscan-eval track` end to end on a MOTChallenge file converted from the palace detections and
// checks its MOTChallenge output against the reference ByteTrack tracks.

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "tests/eval/eval_process.h"
#include "services/inventory_mapping/tracking/palace_reference_data.h"

namespace rackscan::tracking {
namespace {

// The reference tolerance plus the 3-decimal rounding of the result file (pixels).
constexpr double kTolerancePx = 0.01 + 0.0005;


std::filesystem::path MakeTempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "track_eval_test_XXXXXX").string();
  const char* made = mkdtemp(pattern.data());
  EXPECT_NE(made, nullptr);
  return made != nullptr ? std::filesystem::path(made) : std::filesystem::temp_directory_path();
}

// Writes the palace detections as MOTChallenge rows, copying the numbers as they are stored.
void WritePalaceAsMot(const std::filesystem::path& path) {
  std::ifstream stream(PalaceReferenceDataDirectory() + "/detection_results.json");
  ASSERT_TRUE(stream) << "palace data not found";
  const nlohmann::json json = nlohmann::json::parse(stream);
  std::ofstream out(path);
  for (const nlohmann::json& row : json.at("results")) {
    const int frame = std::stoi(row.at("frame_id").get<std::string>()) + 1;
    out << frame << ",-1," << row.at("x").get<std::string>() << "," << row.at("y").get<std::string>() << ","
        << row.at("width").get<std::string>() << "," << row.at("height").get<std::string>() << ","
        << row.at("prob").get<std::string>() << ",-1,-1,-1\n";
  }
}

TEST(TrackEvalTest, WritesMotChallengeResultsThatMatchTheReferenceTracks) {
  const std::filesystem::path dir = MakeTempDir();
  const std::filesystem::path det = dir / "det.txt";
  const std::filesystem::path out = dir / "result.txt";
  WritePalaceAsMot(det);

  const eval::EvalProcessResult run = eval::RunEvalProcess(
      "track",
      "--mot-det " + det.string() + " --out " + out.string() +
          " --association latest-update --track-thresh 0.5 --high-thresh 0.6 --match-thresh 0.8 --track-buffer 30"
          " --frame-rate 30 --json",
      /*with_stderr=*/false);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json summary = nlohmann::json::parse(eval::LastLine(run.output), nullptr, false);
  ASSERT_TRUE(summary.is_object()) << run.output;
  EXPECT_EQ(summary.at("frames").get<int>(), 314);
  EXPECT_EQ(summary.at("tracks").get<int>(), 42);
  EXPECT_EQ(summary.at("rows").get<int>(), 6008);
  EXPECT_GT(summary.at("ms_per_frame").get<double>(), 0.0);

  absl::StatusOr<PalaceReferenceData> reference = ReadPalaceReferenceData(PalaceReferenceDataDirectory());
  ASSERT_TRUE(reference.ok()) << reference.status();
  std::map<std::pair<int, int64_t>, ReferenceTrackBox> expected;
  for (const auto& [frame, boxes] : reference->tracks_by_frame) {
    for (const ReferenceTrackBox& box : boxes) expected[{frame + 1, box.track_id}] = box;
  }

  std::ifstream result(out);
  ASSERT_TRUE(result);
  std::string line;
  size_t rows = 0;
  while (std::getline(result, line)) {
    const std::vector<std::string> fields = absl::StrSplit(line, ',');
    ASSERT_EQ(fields.size(), 10u) << line;
    EXPECT_EQ(fields[7], "-1");
    int frame = 0;
    int64_t id = 0;
    double box[4];
    ASSERT_TRUE(absl::SimpleAtoi(fields[0], &frame) && absl::SimpleAtoi(fields[1], &id)) << line;
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(absl::SimpleAtod(fields[2 + i], &box[i])) << line;
    const auto it = expected.find({frame, id});
    ASSERT_NE(it, expected.end()) << "unexpected row " << line;
    EXPECT_NEAR(box[0], it->second.x, kTolerancePx) << line;
    EXPECT_NEAR(box[1], it->second.y, kTolerancePx) << line;
    EXPECT_NEAR(box[2], it->second.width, kTolerancePx) << line;
    EXPECT_NEAR(box[3], it->second.height, kTolerancePx) << line;
    ++rows;
  }
  EXPECT_EQ(rows, expected.size());
  std::filesystem::remove_all(dir);
}

TEST(TrackEvalTest, FailsLoudlyOnAMalformedDetectionFileOrAnUnknownFlag) {
  const std::filesystem::path dir = MakeTempDir();
  const std::filesystem::path det = dir / "det.txt";
  std::ofstream(det) << "1,-1,10,20,30,40,0.9\n2,-1,10,20\n";
  const std::string base = "--mot-det " + det.string() + " --out " + (dir / "r.txt").string();
  const auto exit_code = [](const std::string& arguments) {
    return eval::RunEvalProcess("track", arguments, /*with_stderr=*/false).exit_code;
  };
  EXPECT_NE(exit_code(base + " --json"), 0);
  std::ofstream(det, std::ios::trunc) << "1,-1,10,20,30,40,0.9\n";
  EXPECT_EQ(exit_code(base + " --json"), 0);
  EXPECT_NE(exit_code(base + " --trak-thresh 0.4"), 0);
  EXPECT_NE(exit_code(base + " --association sideways"), 0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rackscan::tracking
