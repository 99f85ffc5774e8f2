#include "services/inventory_mapping/scoring/map_scoring.h"

#include "gtest/gtest.h"

namespace rackscan::scoring {
namespace {

Cuboid Box(double x, double y, double z) {
  Cuboid cuboid;
  cuboid.center_m = Eigen::Vector3d(x, y, z);
  cuboid.size_m = Eigen::Vector3d(0.4, 0.4, 0.4);
  return cuboid;
}

// `confidence` documents what the callers' maps hold; the matching ignores it.
Cuboid Object(double x, double y, double z, double /*confidence*/) { return Box(x, y, z); }

TEST(MapScoringTest, MatchesOneToOneAndCallsTheFartherDuplicateADoubleCount) {
  const std::vector<Cuboid> truth = {Box(0, 0, 0.5), Box(2, 0, 0.5), Box(4, 0, 0.5)};
  const MapScore score = ScoreMap({Object(0.1, 0, 0.5, 0.6), Object(0.0, 0.05, 0.5, 0.9), Object(2.2, 0, 0.5, 0.8),
                                   Object(9, 9, 0.5, 0.7)},
                                  {Object(4.1, 0, 0.5, 0.3), Object(2.0, 0, 0.5, 0.3)}, truth);
  EXPECT_EQ(score.counted, 4);
  EXPECT_EQ(score.true_positives, 2);
  EXPECT_EQ(score.false_positives, 2);
  EXPECT_EQ(score.double_counts, 1);  // the box 0.1 m off, beside the one 0.05 m off; (9, 9) is far from all
  EXPECT_EQ(score.uncertain_true, 1);
  EXPECT_EQ(score.uncertain_false, 1);  // on a box already counted
  EXPECT_DOUBLE_EQ(score.Precision().value(), 0.5);
  EXPECT_NEAR(score.MeanPositionErrorM().value(), (0.05 + 0.2) / 2, 1e-9);
  EXPECT_EQ(score.matched, (std::vector<bool>{true, true, false}));
  EXPECT_EQ(score.truth_of_counted, (std::vector<int>{-1, 0, 1, -1}));
  EXPECT_EQ(score.claimed_truth_of_double_count, (std::vector<int>{0, -1, -1, -1}));
}

// Boxes closer together than the match radius: taken one by one, the confident object halfway between two
// truth boxes would claim the nearer one, and the object sitting on that box would be left with none in reach.
TEST(MapScoringTest, TheMatchingWithTheMostPairsWinsOverOneThatStartsFromTheMostConfidentBox) {
  const std::vector<Cuboid> truth = {Box(0, 0, 0.5), Box(0.45, 0, 0.5)};
  const MapScore score = ScoreMap({Object(0.2, 0, 0.5, 0.9), Object(-0.1, 0, 0.5, 0.5)}, {}, truth);
  EXPECT_EQ(score.true_positives, 2);
  EXPECT_EQ(score.double_counts, 0);
  EXPECT_EQ(score.truth_of_counted, (std::vector<int>{1, 0}));
  EXPECT_NEAR(score.MeanPositionErrorM().value(), (0.25 + 0.1) / 2, 1e-9);
}

// Among matchings with as many pairs, the one with the least summed distance: the confident box 0.22 m from
// one truth box and 0.23 m from the other gives the nearer one to the box that sits on it.
TEST(MapScoringTest, AmongEquallyLargeMatchingsTheNearestPairsWin) {
  const std::vector<Cuboid> truth = {Box(0, 0, 0.5), Box(0.45, 0, 0.5)};
  const MapScore score = ScoreMap({Object(0.22, 0, 0.5, 0.9), Object(0.05, 0, 0.5, 0.5)}, {}, truth);
  EXPECT_EQ(score.truth_of_counted, (std::vector<int>{1, 0}));
  EXPECT_NEAR(score.position_error_sum_m, 0.23 + 0.05, 1e-9);
}

TEST(MapScoringTest, BoxesAtOtherHeightsOrBeyondTheRadiusDoNotMatch) {
  const std::vector<Cuboid> truth = {Box(0, 0, 0.5)};
  const MapScore score = ScoreMap({Object(0, 0, 1.5, 0.9), Object(0.6, 0, 0.5, 0.9)}, {}, truth);
  EXPECT_EQ(score.true_positives, 0);
  EXPECT_EQ(score.false_positives, 2);
  EXPECT_EQ(score.double_counts, 0);
  EXPECT_EQ(score.Precision(), 0.0);
  EXPECT_FALSE(score.MeanPositionErrorM().has_value()) << "no true positive, no position error";
}

// An empty map has no precision and no position error, rather than a perfect or a zero one.
TEST(MapScoringTest, AnEmptyMapHasNoPrecision) {
  const MapScore score = ScoreMap({}, {}, {Box(0, 0, 0.5)});
  EXPECT_EQ(score.counted, 0);
  EXPECT_FALSE(score.Precision().has_value());
  EXPECT_FALSE(score.MeanPositionErrorM().has_value());
}

}  // namespace
}  // namespace rackscan::scoring
