#include "services/simulator/route_path.h"

#include <cmath>

#include "gtest/gtest.h"

namespace rackscan::sim {
namespace {

TEST(RoutePathTest, FilletsCornersWithTheRequestedRadius) {
  // A 20 x 10 m rectangle with 2 m fillets: length = perimeter - 8 r + 2 pi r.
  auto path = RoutePath::Create({{0, 0}, {20, 0}, {20, 10}, {0, 10}}, /*closed=*/true, 2.0);
  ASSERT_TRUE(path.ok()) << path.status();
  EXPECT_NEAR(path->length_m(), 60.0 - 16.0 + 4.0 * M_PI, 0.02);
  // The fillet of the corner (20, 0) is centred at (18, 2); its midpoint lies at distance 2 from the centre.
  const double s = path->NearestArcLength(Eigen::Vector2d(20, 0), 0.0, 0.0);
  EXPECT_NEAR((path->PointAt(s) - Eigen::Vector2d(18, 2)).norm(), 2.0, 0.01);
}

TEST(RoutePathTest, ClosedPathWrapsAndHeadingFollowsTheSegments) {
  auto path = RoutePath::Create({{0, 0}, {10, 0}, {10, 10}, {0, 10}}, true, 1.0);
  ASSERT_TRUE(path.ok());
  const Eigen::Vector2d a = path->PointAt(3.0);
  const Eigen::Vector2d b = path->PointAt(3.0 + path->length_m());
  EXPECT_NEAR((a - b).norm(), 0.0, 1e-9);
  EXPECT_NEAR(path->HeadingAt(5.0), 0.0, 1e-9);
  EXPECT_NEAR(path->PointAt(5.0).y(), 0.0, 1e-9);
}

TEST(RoutePathTest, RejectsDegenerateInput) {
  EXPECT_FALSE(RoutePath::Create({{0, 0}}, false).ok());
  EXPECT_FALSE(RoutePath::Create({{0, 0}, {0, 0}}, false).ok());
  EXPECT_FALSE(RoutePath::Create({{0, 0}, {1, 0}}, false, -1.0).ok());
  EXPECT_FALSE(RoutePath::Create({{0, 0}, {std::nan(""), 0}}, false).ok());
}

}  // namespace
}  // namespace rackscan::sim
