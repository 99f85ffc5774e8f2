#include "services/vehicle_detection/track_duplicates.h"

#include "gtest/gtest.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr double kLengthM = 2.4;  // a model of 2.4 x 1.1 m (the forklift preset until 2026-12-24)
constexpr double kWidthM = 1.1;

TrackFootprint Track(double x, double y, double vx, bool confirmed = true, int support_points = 0) {
  return TrackFootprint{Pose2{x, y, 0.0}, Eigen::Vector2d(vx, 0.0), confirmed, support_points};
}

TEST(TrackDuplicatesTest, ACentreInsideAnOlderRectangleIsADuplicateWhateverItsMotion) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.0), Track(1.0, 0.4, -1.0, false)}, kLengthM, kWidthM),
            (std::vector<bool>{false, true}));
}

// Side by side, 0.9 m apart across the heading: outside the older rectangle's half width (0.55 m).
TEST(TrackDuplicatesTest, ConfirmedTracksSideBySideThatMoveAlikeAreOneVehicle) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(0, 0.9, 1.4)}, kLengthM, kWidthM),
            (std::vector<bool>{false, true}));
}

TEST(TrackDuplicatesTest, SideBySideTracksStayTwoWhenTheyMoveDifferentlyOrOneIsTentative) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(0, 0.9, 0.8)}, kLengthM, kWidthM),
            (std::vector<bool>{false, false}));
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(0, 0.9, 1.2, false)}, kLengthM, kWidthM),
            (std::vector<bool>{false, false}));
}

// Two vehicles of the model's size could drive this close without overlapping: 1.25 m apart across the
// heading (more than the 1.1 m width), 2.5 m along it (more than the 2.4 m length).
TEST(TrackDuplicatesTest, TracksThatWouldNotOverlapStayTwoEvenWhenTheyMoveAlike) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(0, 1.25, 1.2)}, kLengthM, kWidthM),
            (std::vector<bool>{false, false}));
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(-2.5, 0, 1.2)}, kLengthM, kWidthM),
            (std::vector<bool>{false, false}));
}

// 1.4 m behind along the heading, outside the older rectangle's half length (1.2 m) but within its length:
// a forklift's body and its load. The fit with more support points stays, whichever is older.
TEST(TrackDuplicatesTest, OneBehindTheOtherMovingAlikeIsOneVehicleAndTheBetterSupportedFitStays) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2, true, 20), Track(-1.4, 0, 1.25, true, 60)}, kLengthM, kWidthM),
            (std::vector<bool>{true, false}));
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2, true, 60), Track(-1.4, 0, 1.25, true, 20)}, kLengthM, kWidthM),
            (std::vector<bool>{false, true}));
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2, true, 40), Track(-1.4, 0, 1.25, true, 40)}, kLengthM, kWidthM),
            (std::vector<bool>{false, true}))
      << "on a tie the older stays";
}

// The third track is 0.9 m from the second, which is a duplicate and so no longer holds a vehicle, and 1.8 m
// from the first.
TEST(TrackDuplicatesTest, ADuplicateHoldsNoVehicleForLaterTracks) {
  EXPECT_EQ(FindDuplicateTracks({Track(0, 0, 1.2), Track(0, 0.9, 1.2), Track(0, 1.8, 1.2)}, kLengthM, kWidthM),
            (std::vector<bool>{false, true, false}));
}

TEST(TrackDuplicatesTest, InsideRectangleFollowsTheYaw) {
  const Pose2 turned{1.0, 1.0, M_PI / 2};
  EXPECT_TRUE(InsideRectangle(turned, 1.2, 0.55, Eigen::Vector2d(1.0, 2.1)));
  EXPECT_FALSE(InsideRectangle(turned, 1.2, 0.55, Eigen::Vector2d(2.1, 1.0)));
}

}  // namespace
}  // namespace rackscan::vehicle_detection
