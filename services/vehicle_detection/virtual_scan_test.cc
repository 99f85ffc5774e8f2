#include "services/vehicle_detection/virtual_scan.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"
#include "services/vehicle_detection/scan_differencing.h"
#include "services/vehicle_detection/synthetic_scan.h"

namespace rackscan::vehicle_detection {
namespace {

struct Products {
  PointCloud cloud;
  GroundSegmentation ground;
  std::vector<ClusteredObject> objects;
};

Products Process(const testing::SyntheticScene& scene, const Pose2& ego, uint64_t seed) {
  Products p;
  p.cloud = testing::SimulateScan(scene, ego, {testing::LidarSpec()}, seed);
  p.ground = *SegmentGround(p.cloud, GroundSegmentationOptions());
  ObjectClusterer clusterer(ClusteringOptions{});
  p.objects = clusterer.Cluster(p.cloud, p.ground);
  return p;
}

// The object whose points mostly belong to synthetic box `box`, or -1.
int ObjectOfBox(const Products& p, int box) {
  for (size_t o = 0; o < p.objects.size(); ++o) {
    if (p.cloud.object_ids[p.objects[o].point_indices.front()] == box) return static_cast<int>(o);
  }
  return -1;
}

// The new bins of the object on synthetic box `box` when `scene`, scanned from `ego` (with `seed`), is
// differenced against `before`, taken from `ego_before`; -1 when no object lies on the box.
int NewBinsOfBox(const testing::SyntheticScene& scene, const Pose2& ego, uint64_t seed, int box,
                 const VirtualScan& before, const Pose2& ego_before, const DifferencingOptions& options,
                 double lidar_height_m) {
  const Products p = Process(scene, ego, seed);
  const int object = ObjectOfBox(p, box);
  if (object < 0) return -1;
  const VirtualScan scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions(), lidar_height_m);
  const ScanDifference difference =
      *DifferenceScans(before, ego_before, scan, ego, static_cast<int>(p.objects.size()), options);
  return difference.new_bins_per_object[object];
}

// A hand-made object: points at the given (range, azimuth) pairs.
// Appends one point at (range, azimuth) with its ground-segmentation label and height; returns its index.
int AddPoint(Products* p, double range, double azimuth, PointLabel label, float height_m) {
  p->cloud.points.push_back(CloudPoint{static_cast<float>(range * std::cos(azimuth)),
                                       static_cast<float>(range * std::sin(azimuth)), height_m, 0.0f});
  p->ground.labels.push_back(label);
  p->ground.range_m.push_back(static_cast<float>(range));
  p->ground.azimuth_rad.push_back(static_cast<float>(azimuth));
  p->ground.height_above_ground_m.push_back(height_m);
  return static_cast<int>(p->cloud.points.size()) - 1;
}

Products HandMade(const std::vector<std::pair<double, double>>& range_azimuth) {
  Products p;
  ClusteredObject object;
  for (const auto& [range, azimuth] : range_azimuth) {
    object.point_indices.push_back(AddPoint(&p, range, azimuth, PointLabel::kObstacle, 1.0f));
  }
  p.objects.push_back(object);
  return p;
}

TEST(VirtualScanTest, MarksFreeOccupiedAndOccludedBinsOfAnObjectsSpan) {
  VirtualScanOptions options;
  const double azimuth_a = 0.0025;            // Segment 360.
  const double azimuth_b = 0.0025 + 0.00873;  // Segment 361.
  // b_min = bin 50 (10.05 m), b_max = bin 54 (10.9 m); segment 361's nearest point is in bin 52.
  Products p = HandMade({{10.05, azimuth_a}, {10.9, azimuth_a}, {10.45, azimuth_b}, {10.7, azimuth_b}});
  const VirtualScan scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  ASSERT_EQ(scan.SegmentOf(azimuth_a), 360);
  ASSERT_EQ(scan.SegmentOf(azimuth_b), 361);
  EXPECT_EQ(scan.state(360, 50), BinState::kOccupied);
  EXPECT_EQ(scan.object_at(360, 50), 0);
  for (int bin = 51; bin <= 54; ++bin) EXPECT_EQ(scan.state(360, bin), BinState::kOccluded) << bin;
  EXPECT_EQ(scan.state(361, 50), BinState::kFree);
  EXPECT_EQ(scan.state(361, 51), BinState::kFree);
  EXPECT_EQ(scan.state(361, 52), BinState::kOccupied);
  EXPECT_EQ(scan.state(361, 53), BinState::kOccluded);
  EXPECT_EQ(scan.state(361, 54), BinState::kOccluded);
  EXPECT_EQ(scan.state(361, 55), BinState::kFree) << "beyond the object's span nothing is hidden";
  EXPECT_EQ(scan.state(100, 10), BinState::kFree);
  EXPECT_EQ(scan.CountBins(BinState::kOccupied), 2);
  EXPECT_NEAR(scan.nearest_range_m(361), 10.45, 1e-5);

  options.type = VirtualScanType::kOriginal;
  const VirtualScan original = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  EXPECT_EQ(original.state(361, 52), BinState::kOccupied);
  EXPECT_EQ(original.state(361, 51), BinState::kFree);
  EXPECT_EQ(original.state(361, 200), BinState::kOccluded) << "the original scan hides all behind the nearest";
}

TEST(VirtualScanTest, ImprovedScanKeepsAVehicleSeenOverALowerNearerObjectOccupied) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{8.0, 0.0, M_PI / 2}, 30.0, 0.4, 0.8, 0.0});  // Low wall.
  scene.boxes.push_back(testing::SyntheticBox{Pose2{14.0, 0.0, M_PI / 2}, 4.5, 1.8, 1.6, 0.0});  // Car.
  const Products p = Process(scene, Pose2{}, 6);
  const int wall = ObjectOfBox(p, 0);
  const int car = ObjectOfBox(p, 1);
  ASSERT_GE(wall, 0);
  ASSERT_GE(car, 0);
  VirtualScanOptions options;
  const VirtualScan improved = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  options.type = VirtualScanType::kOriginal;
  const VirtualScan original = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  // Along azimuth 0 the wall is nearest (bin 39, 7.8 m) and the car's face is at 13.1 m (bin 65).
  const int segment = improved.SegmentOf(0.001);
  const int wall_bin = static_cast<int>(improved.nearest_range_m(segment) / improved.bin_size_m());
  EXPECT_NEAR(wall_bin, 39, 1);
  EXPECT_EQ(improved.state(segment, wall_bin), BinState::kOccupied);
  EXPECT_EQ(improved.object_at(segment, wall_bin), wall);
  int car_bin = -1;
  for (int b = 60; b <= 70; ++b) {
    if (improved.object_at(segment, b) == car) car_bin = b;
  }
  ASSERT_NEAR(car_bin, 65, 1) << "the car's face at 13.1 m";
  EXPECT_EQ(improved.state(segment, car_bin), BinState::kOccupied);
  EXPECT_EQ(original.state(segment, car_bin), BinState::kOccluded);
  int improved_car_bins = 0;
  int original_car_bins = 0;
  for (int s = 0; s < improved.num_segments(); ++s) {
    for (int b = 0; b < improved.num_bins(); ++b) {
      improved_car_bins += improved.object_at(s, b) == car;
      original_car_bins += original.object_at(s, b) == car;
    }
  }
  EXPECT_GT(improved_car_bins, 20);
  EXPECT_EQ(original_car_bins, 0) << "in the original scan the hidden car occupies no bin";
}

// A scan built into the buffers of another (a different scene, with marks and an object per bin) is the
// same, bin for bin, as one built fresh.
TEST(VirtualScanTest, BuildingIntoARecycledScanGivesTheSameScanAsBuildingAfresh) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{10.0, 3.0, 0.2}, 4.5, 1.8, 1.5, 0.0});
  testing::SyntheticScene other;
  other.boxes.push_back(testing::SyntheticBox{Pose2{-6.0, -4.0, 0.0}, 1.2, 1.0, 0.4, 0.0});
  other.boxes.push_back(testing::SyntheticBox{Pose2{4.0, -2.0, 1.0}, 4.5, 1.8, 1.5, 0.0});
  const Products p = Process(scene, Pose2{}, 21);
  const Products q = Process(other, Pose2{0.5, 0.2, 0.1}, 22);
  const VirtualScanOptions options;
  const VirtualScan fresh = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  VirtualScan donor = *VirtualScan::Build(q.cloud, q.ground, q.objects, options);
  ASSERT_GT(donor.marked_bins().size(), 0u);
  const VirtualScan recycled = *VirtualScan::Build(p.cloud, p.ground, p.objects, options, 0.0, &donor);
  ASSERT_EQ(recycled.marked_bins().size(), fresh.marked_bins().size());
  int differing_bins = 0;
  for (int segment = 0; segment < options.num_segments; ++segment) {
    EXPECT_EQ(recycled.observed_bins(segment), fresh.observed_bins(segment));
    EXPECT_EQ(recycled.nearest_range_m(segment), fresh.nearest_range_m(segment));
    EXPECT_EQ(recycled.BinCenter(segment, 7), fresh.BinCenter(segment, 7));
    for (int bin = 0; bin < options.num_bins; ++bin) {
      differing_bins += recycled.state(segment, bin) != fresh.state(segment, bin) ||
                        recycled.object_at(segment, bin) != fresh.object_at(segment, bin);
    }
  }
  EXPECT_EQ(differing_bins, 0);
}

// Points beyond the last bin, however far, and NaN are outside the scan. A range over INT_MAX bins (4.3e8 m)
// once became a negative bin and read far before the bins.
TEST(VirtualScanTest, LocatesNothingBeyondTheLastBinNorAtNaN) {
  const VirtualScanOptions options;
  Products p = HandMade({{10.05, 0.0025}});
  const VirtualScan scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, options);
  const double reach_m = options.num_bins * options.bin_size_m;
  int segment = -1;
  int bin = -1;
  ASSERT_TRUE(scan.Locate(Eigen::Vector2d(reach_m - 0.01, 0.0), &segment, &bin));
  EXPECT_EQ(bin, options.num_bins - 1);
  for (const double x : {reach_m, 1e9, 1e12, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_FALSE(scan.Locate(Eigen::Vector2d(x, 0.0), &segment, &bin)) << x;
    EXPECT_EQ(scan.StateAt(Eigen::Vector2d(x, 0.0)), BinState::kUnknown) << x;
  }
}

TEST(VirtualScanTest, RejectsMalformedOptions) {
  Products p = HandMade({{5.0, 0.0}});
  VirtualScanOptions options;
  options.num_bins = 0;
  EXPECT_EQ(VirtualScan::Build(p.cloud, p.ground, p.objects, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ScanDifferencingTest, FindsNewAndVanishedBinsOfAMovedBoxAndMakesItACandidate) {
  testing::SyntheticScene before;
  before.boxes.push_back(testing::SyntheticBox{Pose2{10.0, 3.0, 0.0}, 4.5, 1.8, 1.5, 0.0});
  before.boxes.push_back(testing::SyntheticBox{Pose2{-8.0, -6.0, 0.5}, 2.0, 2.0, 1.0, 0.0});  // Static.
  testing::SyntheticScene after = before;
  after.boxes[0].pose_map.x_m += 0.8;
  after.boxes[0].pose_map.y_m -= 0.6;
  const Pose2 ego_before{0.0, 0.0, 0.0};
  const Pose2 ego_after{0.5, 0.1, 0.05};  // The ego vehicle moved too.
  const Products a = Process(before, ego_before, 7);
  const Products b = Process(after, ego_after, 8);
  VirtualScanOptions options;
  const VirtualScan scan_a = *VirtualScan::Build(a.cloud, a.ground, a.objects, options);
  const VirtualScan scan_b = *VirtualScan::Build(b.cloud, b.ground, b.objects, options);
  const ScanDifference difference =
      *DifferenceScans(scan_a, ego_before, scan_b, ego_after, static_cast<int>(b.objects.size()), DifferencingOptions());
  EXPECT_GT(difference.CountOf(ChangeType::kNew), 5);
  EXPECT_GT(difference.CountOf(ChangeType::kVanished), 5);
  const int moved = ObjectOfBox(b, 0);
  const int parked = ObjectOfBox(b, 1);
  ASSERT_GE(moved, 0);
  ASSERT_GE(parked, 0);
  EXPECT_NE(std::find(difference.dynamic_candidates.begin(), difference.dynamic_candidates.end(), moved),
            difference.dynamic_candidates.end());
  EXPECT_EQ(std::find(difference.dynamic_candidates.begin(), difference.dynamic_candidates.end(), parked),
            difference.dynamic_candidates.end());
  // Changes carry map coordinates; most new bins lie at the moved box.
  int new_bins = 0;
  int new_bins_at_box = 0;
  for (const ChangedBin& change : difference.changes) {
    if (change.type != ChangeType::kNew) continue;
    ++new_bins;
    new_bins_at_box += (change.map_xy_m - Eigen::Vector2d(10.8, 2.4)).norm() < 4.0;
  }
  EXPECT_GT(static_cast<double>(new_bins_at_box) / new_bins, 0.5);
}

// Ego-motion aliasing leaves a few new bins on static objects (motion evidence rejects those later); a moved
// box makes far more. (Vanished bins alias more: the static scene's count is of the same order.)
TEST(ScanDifferencingTest, AStaticSceneSeenFromAMovingVehicleChangesFarLessThanAMovedBox) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{10.0, 3.0, 0.2}, 4.5, 1.8, 1.5, 0.0});
  const Pose2 ego_before{0.0, 0.0, 0.0};
  const Pose2 ego_after{0.6, 0.05, 0.02};
  testing::SyntheticScene moved = scene;
  moved.boxes[0].pose_map.x_m += 0.8;
  moved.boxes[0].pose_map.y_m -= 0.6;
  const Products a = Process(scene, ego_before, 9);
  const Products still = Process(scene, ego_after, 10);
  const Products after = Process(moved, ego_after, 10);
  const VirtualScan scan_a = *VirtualScan::Build(a.cloud, a.ground, a.objects, VirtualScanOptions());
  const VirtualScan scan_still = *VirtualScan::Build(still.cloud, still.ground, still.objects, VirtualScanOptions());
  const VirtualScan scan_moved = *VirtualScan::Build(after.cloud, after.ground, after.objects, VirtualScanOptions());
  const ScanDifference static_difference = *DifferenceScans(scan_a, ego_before, scan_still, ego_after,
                                                            static_cast<int>(still.objects.size()), DifferencingOptions());
  const ScanDifference moved_difference = *DifferenceScans(scan_a, ego_before, scan_moved, ego_after,
                                                           static_cast<int>(after.objects.size()), DifferencingOptions());
  // 20 against 50 new bins: part of the moved box's near face lies behind where the box was, beyond the range
  // the first scan saw at vehicle height (no ray over the 1.5 m box came back from the floor behind it), and
  // is rightly not new.
  EXPECT_LT(2 * static_difference.CountOf(ChangeType::kNew), moved_difference.CountOf(ChangeType::kNew));
}

// A surface that only comes into view is not new: a box hidden behind a 3 m wall (above the lidar, so
// nothing was observed behind it) shows up once the vehicle has driven past the wall's end. The same box
// appearing in open floor the lidar saw free is new.
TEST(ScanDifferencingTest, ASurfaceComingIntoViewBehindATallObjectIsNotNew) {
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{6.0, 0.0, 0.0}, 0.3, 6.0, 3.0, 0.0});   // Tall wall.
  scene.boxes.push_back(testing::SyntheticBox{Pose2{10.0, 0.0, 0.0}, 1.2, 1.2, 1.0, 0.0});  // Box behind it.
  const Pose2 ego_hidden{0.0, 0.0, 0.0};
  const Pose2 ego_in_view{0.0, 9.0, 0.0};
  const Products hidden = Process(scene, ego_hidden, 21);
  const Products in_view = Process(scene, ego_in_view, 22);
  ASSERT_EQ(ObjectOfBox(hidden, 1), -1) << "the box must be hidden behind the wall in the first scan";
  const int box = ObjectOfBox(in_view, 1);
  ASSERT_GE(box, 0);
  const VirtualScan scan_hidden = *VirtualScan::Build(hidden.cloud, hidden.ground, hidden.objects, VirtualScanOptions());
  const VirtualScan scan_in_view =
      *VirtualScan::Build(in_view.cloud, in_view.ground, in_view.objects, VirtualScanOptions());
  const ScanDifference came_into_view = *DifferenceScans(scan_hidden, ego_hidden, scan_in_view, ego_in_view,
                                                         static_cast<int>(in_view.objects.size()), DifferencingOptions());
  EXPECT_EQ(came_into_view.new_bins_per_object[box], 0);

  testing::SyntheticScene empty_floor;
  empty_floor.boxes.push_back(scene.boxes[0]);
  const Products before_box = Process(empty_floor, ego_in_view, 23);
  const VirtualScan scan_before_box =
      *VirtualScan::Build(before_box.cloud, before_box.ground, before_box.objects, VirtualScanOptions());
  const ScanDifference appeared = *DifferenceScans(scan_before_box, ego_in_view, scan_in_view, ego_in_view,
                                                   static_cast<int>(in_view.objects.size()), DifferencingOptions());
  EXPECT_GT(appeared.new_bins_per_object[box], 5);
}

// The floor range of a segment is its nearest ground return; segments that have none take the smallest.
// Marked bins carry the top of the object in their segment.
TEST(VirtualScanTest, RecordsEachSegmentsFloorRangeAndTheObjectTopOfEachMarkedBin) {
  Products p = HandMade({{10.05, 0.0025}, {10.9, 0.0025}});
  p.ground.height_above_ground_m[1] = 1.7f;  // The far point is the object's top in segment 360.
  AddPoint(&p, 4.9, 1.0, PointLabel::kGround, 0.0f);
  AddPoint(&p, 6.0, 1.0, PointLabel::kGround, 0.0f);
  AddPoint(&p, 5.2, -1.0, PointLabel::kGround, 0.0f);
  const VirtualScan scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions());
  EXPECT_NEAR(scan.floor_range_m(scan.SegmentOf(1.0)), 4.9, 1e-5);
  EXPECT_NEAR(scan.floor_range_m(scan.SegmentOf(-1.0)), 5.2, 1e-5);
  EXPECT_NEAR(scan.floor_range_m(scan.SegmentOf(2.5)), 4.9, 1e-5) << "no ground return: the smallest";
  ASSERT_FALSE(scan.marked_bins().empty());
  for (const MarkedBin& marked : scan.marked_bins()) {
    EXPECT_EQ(marked.segment, 360);
    EXPECT_FLOAT_EQ(marked.top_height_m, 1.7f);
  }
  VirtualScanOptions original;
  original.type = VirtualScanType::kOriginal;
  const VirtualScan original_scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, original);
  ASSERT_FALSE(original_scan.marked_bins().empty());
  for (const MarkedBin& marked : original_scan.marked_bins()) EXPECT_FLOAT_EQ(marked.top_height_m, 1.7f);
}

// A cart's rear face 5.3 m ahead of a lidar 2.05 m up, where the lowest beam meets the floor: it hides the floor
// there, and the segment's nearest ground return is the far end of its shadow, 8.9 m out. Read from the ground
// alone, the modelled beam would pass 0.83 m above the floor at the face; the face's own return at 0.31 m
// bounds the floor range to 5.3 x 2.05 / (2.05 - 0.31) = 6.24 m. A return above the lidar bounds nothing.
TEST(VirtualScanTest, AnObstacleReturnLowOnTheBeamBoundsTheFloorRange) {
  constexpr double kLidarHeightM = 2.05;
  Products p = HandMade({{5.3, 0.0025}, {5.3, 0.0025}});
  p.ground.height_above_ground_m[0] = 0.31f;
  p.ground.height_above_ground_m[1] = 0.9f;
  AddPoint(&p, 8.9, 0.0025, PointLabel::kGround, 0.0f);
  AddPoint(&p, 4.0, -1.0, PointLabel::kObstacle, 2.3f);  // over the lidar: no bound
  AddPoint(&p, 4.9, -1.0, PointLabel::kGround, 0.0f);
  const VirtualScan ground_only = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions());
  EXPECT_NEAR(ground_only.floor_range_m(ground_only.SegmentOf(0.0025)), 8.9, 1e-5);
  const VirtualScan bounded =
      *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions(), kLidarHeightM);
  EXPECT_NEAR(bounded.floor_range_m(bounded.SegmentOf(0.0025)), 5.3 * kLidarHeightM / (kLidarHeightM - 0.31), 1e-4);
  EXPECT_NEAR(bounded.floor_range_m(bounded.SegmentOf(-1.0)), 4.9, 1e-5);
}

// The near blind zone of a roof lidar: the lowest beam comes down to the top of a 1 m high pallet only
// 1.8 m out, so the pallet beside the vehicle shows only the part of its top beyond that, and as the
// vehicle drives on, more of the top comes into view behind it, where the earlier scan's rays passed over it
// to the floor ("free"). Without the blind-zone test those bins are new, as if the pallet moved; with it
// they are not, while a 2 m high box that really arrived on free floor is still new.
TEST(ScanDifferencingTest, TheTopOfALowObjectComingOutOfTheBlindZoneIsNotNew) {
  const testing::LidarSpec lidar;  // 1.8 m high, lowest beam -0.42 rad: the floor from 4.0 m on.
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{-0.8, 1.5, 0.0}, 1.2, 1.2, 1.0, 0.0});  // Low pallet.
  const Pose2 ego_before{-0.8, 0.0, 0.0};
  const Pose2 ego_after{0.4, 0.0, 0.0};
  const Products before = Process(scene, ego_before, 31);
  const Products after = Process(scene, ego_after, 32);
  const int pallet = ObjectOfBox(after, 0);
  ASSERT_GE(pallet, 0);
  const VirtualScan scan_before =
      *VirtualScan::Build(before.cloud, before.ground, before.objects, VirtualScanOptions());
  const VirtualScan scan_after = *VirtualScan::Build(after.cloud, after.ground, after.objects, VirtualScanOptions());
  const int num_objects = static_cast<int>(after.objects.size());
  DifferencingOptions without_test;
  const ScanDifference phantom =
      *DifferenceScans(scan_before, ego_before, scan_after, ego_after, num_objects, without_test);
  EXPECT_GE(phantom.new_bins_per_object[pallet], without_test.min_new_bins)
      << "the effect the test removes must be there without it";
  DifferencingOptions with_test;
  with_test.lidar_height_m = lidar.mount_in_vehicle_m.z();
  const ScanDifference difference =
      *DifferenceScans(scan_before, ego_before, scan_after, ego_after, num_objects, with_test);
  EXPECT_EQ(difference.new_bins_per_object[pallet], 0);

  testing::SyntheticScene arrived = scene;
  arrived.boxes.push_back(testing::SyntheticBox{Pose2{-2.0, -2.5, 0.0}, 2.4, 1.1, 2.0, 0.0});  // Tall box.
  EXPECT_GE(NewBinsOfBox(arrived, ego_after, 33, 1, scan_before, ego_before, with_test, 0.0), 5);
}

// Each object casts its shadow per segment from the return whose beam descends least; one reaching the
// lidar's height there casts none (a rack is open below its beams), and without a lidar height there are none.
TEST(VirtualScanTest, ALowObjectCastsAShadowFromItsHighestReturnAndOneReachingTheLidarNone) {
  constexpr double kLidarHeightM = 2.0;
  const double azimuth_low = 0.0025;  // Segment 360.
  const double azimuth_tall = 1.0;
  Products p;
  ClusteredObject low;
  low.point_indices.push_back(AddPoint(&p, 5.05, azimuth_low, PointLabel::kObstacle, 0.5f));
  low.point_indices.push_back(AddPoint(&p, 5.45, azimuth_low, PointLabel::kObstacle, 1.0f));  // descent 0.183
  ClusteredObject tall;
  tall.point_indices.push_back(AddPoint(&p, 8.05, azimuth_tall, PointLabel::kObstacle, 1.0f));
  tall.point_indices.push_back(AddPoint(&p, 8.05, azimuth_tall, PointLabel::kObstacle, 2.5f));
  p.objects = {low, tall};
  const VirtualScan scan = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions(), kLidarHeightM);
  const int segment = scan.SegmentOf(azimuth_low);
  ASSERT_EQ(scan.shadows_end(segment) - scan.shadows_begin(segment), 1);
  EXPECT_EQ(scan.shadows_begin(segment)->nearest_bin, 25);
  EXPECT_NEAR(scan.shadows_begin(segment)->descent, (kLidarHeightM - 1.0) / 5.45, 1e-6);
  const int tall_segment = scan.SegmentOf(azimuth_tall);
  EXPECT_EQ(scan.shadows_end(tall_segment) - scan.shadows_begin(tall_segment), 0);

  const VirtualScan without_height = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions());
  EXPECT_EQ(without_height.shadows_end(segment) - without_height.shadows_begin(segment), 0);
}

// A low pallet stack hidden behind a taller one comes into view as the AGV moves aside. The earlier scan
// marked its bins free (the improved scan's rule beyond an object's span) though its beams there passed
// above the stack's top; the shadow test keeps the stack from looking as if it had just arrived, while a box
// standing higher than that shadow, really new there, still is new.
TEST(ScanDifferencingTest, ALowObjectComingOutOfTheShadowOfAnotherIsNotNewWithTheShadowTest) {
  const testing::LidarSpec lidar;
  testing::SyntheticScene scene;
  scene.boxes.push_back(testing::SyntheticBox{Pose2{6.0, 0.0, 0.0}, 0.6, 1.0, 1.2, 0.0});  // Front stack.
  scene.boxes.push_back(testing::SyntheticBox{Pose2{7.5, 0.0, 0.0}, 0.6, 1.0, 0.8, 0.0});  // Hidden stack.
  const Pose2 ego_before{0.0, 0.0, 0.0};
  const Pose2 ego_after{0.0, 4.0, 0.0};
  const Products before = Process(scene, ego_before, 41);
  const Products after = Process(scene, ego_after, 42);
  ASSERT_LT(ObjectOfBox(before, 1), 0) << "the front stack hides the low one at first";
  const int hidden = ObjectOfBox(after, 1);
  ASSERT_GE(hidden, 0);
  const double lidar_height_m = lidar.mount_in_vehicle_m.z();
  const VirtualScan scan_before =
      *VirtualScan::Build(before.cloud, before.ground, before.objects, VirtualScanOptions(), lidar_height_m);
  const VirtualScan scan_after =
      *VirtualScan::Build(after.cloud, after.ground, after.objects, VirtualScanOptions(), lidar_height_m);
  const int num_objects = static_cast<int>(after.objects.size());
  DifferencingOptions blind_zone_only;
  blind_zone_only.lidar_height_m = lidar_height_m;
  const ScanDifference phantom =
      *DifferenceScans(scan_before, ego_before, scan_after, ego_after, num_objects, blind_zone_only);
  EXPECT_GE(phantom.new_bins_per_object[hidden], blind_zone_only.min_new_bins)
      << "the effect the test removes must be there without it";
  DifferencingOptions with_shadows = blind_zone_only;
  with_shadows.shadow_test = true;
  const ScanDifference difference =
      *DifferenceScans(scan_before, ego_before, scan_after, ego_after, num_objects, with_shadows);
  EXPECT_EQ(difference.new_bins_per_object[hidden], 0);

  testing::SyntheticScene arrived = scene;
  arrived.boxes[1].height_m = 1.8;  // Above the front stack's shadow there (1.13 m at 7 m).
  EXPECT_GE(NewBinsOfBox(arrived, ego_after, 43, 1, scan_before, ego_before, with_shadows, lidar_height_m),
            with_shadows.min_new_bins);
}

TEST(ScanDifferencingTest, RejectsScansOfDifferentGeometry) {
  Products p = HandMade({{5.0, 0.0}});
  VirtualScanOptions coarse;
  coarse.num_bins = 100;
  const VirtualScan a = *VirtualScan::Build(p.cloud, p.ground, p.objects, VirtualScanOptions());
  const VirtualScan b = *VirtualScan::Build(p.cloud, p.ground, p.objects, coarse);
  EXPECT_EQ(DifferenceScans(a, Pose2{}, b, Pose2{}, 1, DifferencingOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan::vehicle_detection
