#include "services/vehicle_detection/likelihood_field_model.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"
#include "services/vehicle_detection/virtual_scan_ray_model.h"

namespace rackscan::vehicle_detection {
namespace {

MeasurementModelOptions CarModel() {
  MeasurementModelOptions options;
  options.length_m = 4.0;
  options.width_m = 2.0;
  options.sigma_m = 0.1;
  options.surface_thickness_m = 0.2;
  options.outside_margin_m = 0.5;
  return options;
}

TEST(FastErfTest, MatchesStdErfToOneInAMillion) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> x(-6.0, 6.0);
  for (int i = 0; i < 100000; ++i) {
    const double value = x(rng);
    ASSERT_NEAR(FastErf(value), std::erf(value), 1e-6) << value;
  }
}

TEST(RectangleIntegralTest, IsOneForAPointWellInsideTheRectangle) {
  EXPECT_NEAR(RectangleIntegralByQuarterPlanes(Eigen::Vector2d(0.1, -0.2), -2.0, 2.0, -1.0, 1.0, 0.1), 1.0, 1e-9);
}

TEST(RectangleIntegralTest, IsZeroFarOutsideAndHalfOnAnEdgeAndAQuarterAtACorner) {
  EXPECT_NEAR(RectangleIntegralByQuarterPlanes(Eigen::Vector2d(5.0, 0.0), -2.0, 2.0, -1.0, 1.0, 0.1), 0.0, 1e-9);
  EXPECT_NEAR(RectangleIntegralByQuarterPlanes(Eigen::Vector2d(2.0, 0.0), -2.0, 2.0, -1.0, 1.0, 0.1), 0.5, 1e-6);
  EXPECT_NEAR(RectangleIntegralByQuarterPlanes(Eigen::Vector2d(2.0, 1.0), -2.0, 2.0, -1.0, 1.0, 0.1), 0.25, 1e-6);
}

TEST(LikelihoodFieldModelTest, RegionIntegralsMatchTheQuarterPlaneFormula) {
  const MeasurementModelOptions options = CarModel();
  const LikelihoodFieldModel model(options);
  // Vehicle at the origin, x along the length; the viewpoint in front-left sees the +x and +y edges.
  const Pose2 vehicle{0.0, 0.0, 0.0};
  const Eigen::Vector2d viewpoint(10.0, 8.0);
  const double xi = 1.9, xs = 2.1, xo = 2.6, yi = 0.9, ys = 1.1, yo = 1.6;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d q(u(rng), 0.6 * u(rng));
    const RegionIntegrals integrals = model.Integrals(vehicle, q, viewpoint);
    ASSERT_TRUE(integrals.length_surface_visible);
    ASSERT_TRUE(integrals.width_surface_visible);
    const double sigma = options.sigma_m;
    EXPECT_NEAR(integrals.length_surface, RectangleIntegralByQuarterPlanes(q, -xs, xs, yi, ys, sigma), 1e-5);
    EXPECT_NEAR(integrals.width_surface, RectangleIntegralByQuarterPlanes(q, xi, xs, -ys, yi, sigma), 1e-5);
    EXPECT_NEAR(integrals.inside, RectangleIntegralByQuarterPlanes(q, -xi, xi, -yi, yi, sigma), 1e-5);
    EXPECT_NEAR(integrals.outside,
                RectangleIntegralByQuarterPlanes(q, -xo, xo, -yo, yo, sigma) -
                    RectangleIntegralByQuarterPlanes(q, -xs, xs, -ys, ys, sigma),
                1e-5);
  }
}

TEST(LikelihoodFieldModelTest, VisibleEdgeTestPicksTheEdgesFacingTheViewpoint) {
  const LikelihoodFieldModel model(CarModel());
  const Pose2 vehicle{0.0, 0.0, 0.0};
  // Directly behind: only the rear (width) surface faces the viewpoint.
  RegionIntegrals behind = model.Integrals(vehicle, Eigen::Vector2d(-2.0, 0.0), Eigen::Vector2d(-10.0, 0.0));
  EXPECT_TRUE(behind.width_surface_visible);
  EXPECT_FALSE(behind.length_surface_visible);
  EXPECT_GT(behind.width_surface, 0.4);
  // A point on the front edge seen from behind lies on an invisible edge: no surface mass.
  RegionIntegrals far_edge = model.Integrals(vehicle, Eigen::Vector2d(2.0, 0.0), Eigen::Vector2d(-10.0, 0.0));
  EXPECT_NEAR(far_edge.width_surface, 0.0, 1e-9);
  // From the right side: the -y long edge.
  RegionIntegrals right = model.Integrals(vehicle, Eigen::Vector2d(0.0, -1.0), Eigen::Vector2d(0.0, -10.0));
  EXPECT_TRUE(right.length_surface_visible);
  EXPECT_FALSE(right.width_surface_visible);
  EXPECT_GT(right.length_surface, 0.4);
  // Viewpoint inside the vehicle: impossible.
  EXPECT_TRUE(model.Integrals(vehicle, Eigen::Vector2d(1.0, 0.0), Eigen::Vector2d(0.5, 0.2)).viewpoint_inside);
}

TEST(LikelihoodFieldModelTest, AlphaNormalizesTheWeightedRegionAreas) {
  const MeasurementModelOptions o = CarModel();
  const LikelihoodFieldModel model(o);
  const double area0 = 4.2 * 0.2, area1 = (1.1 + 0.9) * 0.2, area2 = 3.8 * 1.8, area3 = 5.2 * 3.2 - 4.2 * 2.2;
  const double expected = 1.0 / std::sqrt(o.c0_length_surface * o.c0_length_surface * area0 +
                                          o.c1_width_surface * o.c1_width_surface * area1 +
                                          o.c2_inside * o.c2_inside * area2 + o.c3_outside * o.c3_outside * area3);
  EXPECT_NEAR(model.Alpha(true, true), expected, 1e-9);
  EXPECT_GT(model.Alpha(false, true), model.Alpha(true, true));
}

// Points along the visible L of a vehicle at `pose` seen from the origin.
std::vector<Eigen::Vector2d> LShape(const Pose2& pose, double length, double width) {
  std::vector<Eigen::Vector2d> points;
  for (double x = -0.5 * length; x <= 0.5 * length; x += 0.1) points.push_back(pose.Apply({x, -0.5 * width}));
  for (double y = -0.5 * width; y <= 0.5 * width; y += 0.1) points.push_back(pose.Apply({-0.5 * length, y}));
  return points;
}

TEST(LikelihoodFieldModelTest, ScoresTheTruePoseAboveShiftedAndRotatedOnes) {
  const LikelihoodFieldModel model(CarModel());
  const Pose2 truth{10.0, 6.0, 0.4};
  ScanEvidence evidence;
  evidence.points_map_m = LShape(truth, 4.0, 2.0);
  const double best = model.LogLikelihood(truth, evidence);
  EXPECT_GT(best, 0.0);
  EXPECT_GT(best, model.LogLikelihood(Pose2{10.3, 6.0, 0.4}, evidence));
  EXPECT_GT(best, model.LogLikelihood(Pose2{10.0, 6.3, 0.4}, evidence));
  EXPECT_GT(best, model.LogLikelihood(Pose2{10.0, 6.0, 0.55}, evidence));
  // Points just outside the rectangle fall in the outside ring and score negative.
  EXPECT_LT(model.LogLikelihood(Pose2{10.0, 6.0, 0.4}.Compose(Pose2{0.0, 1.4, 0.0}), evidence),
            0.2 * best);
  // A rectangle that contains the viewpoint is impossible.
  EXPECT_EQ(model.LogLikelihood(Pose2{0.0, 0.0, 0.0}, evidence), kImpossibleLogLikelihood);
}

TEST(VirtualScanRayModelTest, NeedsAVirtualScan) {
  const VirtualScanRayModel model(CarModel());
  EXPECT_EQ(model.LogLikelihood(Pose2{10.0, 0.0, 0.0}, ScanEvidence()), kImpossibleLogLikelihood);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
