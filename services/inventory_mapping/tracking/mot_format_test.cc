#include "services/inventory_mapping/tracking/mot_format.h"

#include "gtest/gtest.h"

namespace rackscan::tracking {
namespace {

TEST(MotFormatTest, ParsesDetectionRowsByFrameAndIgnoresExtraColumnsAndBlankLines) {
  const std::string text =
      "1,-1,10.5,20,30,40,0.9,-1,-1,-1\n"
      "\n"
      "1,-1,100,200,10,20,0.3\n"
      "3,-1,5,6,7,8,0.75,-1,-1,-1\r\n";
  absl::StatusOr<std::map<int64_t, std::vector<Detection>>> parsed = ParseMotDetections(text, "det.txt");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->size(), 2u);
  ASSERT_EQ(parsed->at(1).size(), 2u);
  const Detection& first = parsed->at(1)[0];
  EXPECT_FLOAT_EQ(first.x_min, 10.5f);
  EXPECT_FLOAT_EQ(first.y_min, 20.0f);
  EXPECT_FLOAT_EQ(first.x_max, 40.5f);
  EXPECT_FLOAT_EQ(first.y_max, 60.0f);
  EXPECT_FLOAT_EQ(first.score, 0.9f);
  EXPECT_FLOAT_EQ(parsed->at(3)[0].score, 0.75f);
}

TEST(MotFormatTest, RejectsMalformedRowsNamingTheLine) {
  const struct {
    const char* text;
    const char* expected_fragment;
  } cases[] = {
      {"1,-1,10,20,30\n", "det.txt:1: expected at least 7"},
      {"1,-1,10,20,30,40,0.9\n0,-1,10,20,30,40,0.9\n", "det.txt:2: frame must be"},
      {"1,-1,abc,20,30,40,0.9\n", "column 3"},
      {"1,-1,10,20,nan,40,0.9\n", "column 5"},
      {"1,-1,10,20,-30,40,0.9\n", "width and height"},
  };
  for (const auto& test_case : cases) {
    absl::StatusOr<std::map<int64_t, std::vector<Detection>>> parsed = ParseMotDetections(test_case.text, "det.txt");
    ASSERT_FALSE(parsed.ok()) << test_case.text;
    EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(parsed.status().message().find(test_case.expected_fragment), std::string::npos) << parsed.status();
  }
}

TEST(MotFormatTest, ReportsAMissingFileAsNotFound) {
  EXPECT_EQ(ReadMotDetections("/nonexistent/det.txt").status().code(), absl::StatusCode::kNotFound);
}

TEST(MotFormatTest, FormatsAResultRowWithTopLeftCornerAndSize) {
  Track track;
  track.id = 7;
  track.x_min = 10.0f;
  track.y_min = 20.0f;
  track.x_max = 40.25f;
  track.y_max = 60.0f;
  track.score = 0.5f;
  EXPECT_EQ(FormatMotResultRow(3, track), "3,7,10.000,20.000,30.250,40.000,0.500000,-1,-1,-1\n");
}

}  // namespace
}  // namespace rackscan::tracking
