#include "services/vehicle_detection/vehicle_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "services/vehicle_detection/constant_velocity_filter.h"
#include "services/vehicle_detection/scaling_series.h"
#include "services/vehicle_detection/track_duplicates.h"

namespace rackscan::vehicle_detection {
namespace {

// Scaling Series size of a track update (a local search around the prediction).
constexpr int kTrackUpdateStages = 7;
constexpr int kTrackUpdateParticles = 32;
constexpr int kTrackUpdateFirstStageMultiplier = 2;
// Points per evaluation of a track update (a local search needs fewer than a fit from scratch).
constexpr int kTrackUpdateMaxPoints = 96;
// The 90-degree alternative fit is a local search too.
constexpr int kRotatedFitFirstStageMultiplier = 1;
// Support points at which the confidence's support factor reaches 1 - 1/e.
constexpr double kConfidenceSupportScale = 15.0;
// Candidates closer than this to a track's centre, beyond half the vehicle diagonal, belong to it, metres.
constexpr double kExplainedMarginM = 0.5;
// The same margin for the second differencing's candidates, metres: an object this near a track is taken for
// another part of that track's vehicle (the older scan shows such a part moved by the whole vehicle's motion,
// and a track born on it lags the vehicle).
constexpr double kSlowExplainedMarginM = 1.4;
// The second differencing runs on every this many scans: a truck slow enough to need it is found a scan later
// at most, and it halves the cost (on the benchmark's scans 10.7 ms per scan run every scan, against 7.7 ms
// without it).
constexpr int64_t kSlowDifferenceEveryScans = 2;
// Most scans kept for the reference search (bounds memory at high scan rates).
constexpr size_t kMaxHistoryScans = 32;
// At most this many dynamic candidates are fitted per scan (each costs 2-5 ms: the fit, its rotated
// alternative and one or two velocity searches). The simulated warehouse gives a few per scan; a scan of
// hundreds of moved pillars gave 1000 fits and 3.7 s, and one such request held the detector for minutes.
constexpr int kMaxCandidateFitsPerScan = 64;
// Poses farther than this from the map origin on some axis are refused, metres: no map frame in use spans more
// (UTM northings stay below 1e7 m).
constexpr double kMaxAbsPoseCoordinateM = 1e7;
// A velocity more than this off the fitted length axis counts as sideways, radians.
constexpr double kSidewaysMotionRad = 30.0 * M_PI / 180.0;
// A fit rotated by 90 degrees that scores at least this share of the best is a second hypothesis.
constexpr double kAmbiguousFitScoreRatio = 0.9;
// An object nearer than its segment's floor range whose points span less than this in height is a flat
// sliver, metres (see FlatSliversInBlindZone).
constexpr double kFlatSliverHeightSpanM = 0.05;

double Diagonal(const MeasurementModelOptions& m) { return std::hypot(m.length_m, m.width_m); }

// Per object: true when it lies nearer than its segment's floor range (where the lowest beam has not yet
// reached the floor) and its points span less than kFlatSliverHeightSpanM in height. There the lidar sees a
// low object's flat top only along the line where the lowest beam grazes it, a line fixed to the AGV, so as
// the AGV drives the sliver moves with it and gives a fit and motion evidence as a vehicle following it
// would. A vehicle that near shows a vertical face over many beams (a few centimetres apart at that range).
// Such a sliver is left out of every fit and candidate.
std::vector<bool> FlatSliversInBlindZone(const std::vector<ClusteredObject>& objects, const GroundSegmentation& ground,
                                         const VirtualScan& scan) {
  std::vector<bool> sliver(objects.size(), false);
  for (size_t o = 0; o < objects.size(); ++o) {
    const ClusteredObject& object = objects[o];
    if (object.point_indices.empty() || object.max_height_m - object.min_height_m >= kFlatSliverHeightSpanM) continue;
    float nearest_m = std::numeric_limits<float>::infinity();
    int nearest_index = object.point_indices.front();
    for (const int index : object.point_indices) {
      if (ground.range_m[index] < nearest_m) {
        nearest_m = ground.range_m[index];
        nearest_index = index;
      }
    }
    sliver[o] = nearest_m < scan.floor_range_m(scan.SegmentOf(ground.azimuth_rad[nearest_index]));
  }
  return sliver;
}

// `yaw` or `yaw + pi`, whichever points closer to `direction_rad`.
double AlignHeading(double yaw_rad, double direction_rad) {
  return std::abs(WrapAngleRad(yaw_rad - direction_rad)) <= 0.5 * M_PI ? WrapAngleRad(yaw_rad)
                                                                      : WrapAngleRad(yaw_rad + M_PI);
}

// A fitted rectangle as reported: heading, the side along it and the side across it.
struct HeadedRectangle {
  double yaw_rad = 0.0;
  double length_m = 0.0;
  double width_m = 0.0;
};

// The rectangle fitted at yaw `fitted_yaw_rad` with sides (length_m, width_m), headed along its travel: of its
// two axes the one closer to `velocity_direction_rad` (within 45 degrees of it) becomes the heading, pointed
// along the velocity, and when that is the width axis the sides swap, so the rectangle stays the fitted one.
// Vehicles drive along their body axis; a fit lying across its velocity is a vehicle shorter than the model.
HeadedRectangle HeadAlongVelocity(double fitted_yaw_rad, double length_m, double width_m,
                                  double velocity_direction_rad) {
  const double off_axis_rad = std::abs(WrapAngleRad(2.0 * (fitted_yaw_rad - velocity_direction_rad))) / 2.0;
  if (off_axis_rad <= 0.25 * M_PI) {
    return {AlignHeading(fitted_yaw_rad, velocity_direction_rad), length_m, width_m};
  }
  return {AlignHeading(fitted_yaw_rad + 0.5 * M_PI, velocity_direction_rad), width_m, length_m};
}

// Relabels as ignored the obstacle returns of `cloud` (vehicle frame) that lie, in the map frame, outside `floor`
// shrunk by `margin_m` on every side: the building's walls and what stands past them.
void IgnoreReturnsOutsideFloor(const PointCloud& cloud, const Rigid3& map_from_vehicle, const FloorRectangle& floor,
                               double margin_m, GroundSegmentation* ground) {
  const Eigen::Vector2d inner_min = floor.min_m.array() + margin_m;
  const Eigen::Vector2d inner_max = floor.max_m.array() - margin_m;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    if (ground->labels[i] != PointLabel::kObstacle) continue;
    const CloudPoint& p = cloud.points[i];
    const Eigen::Vector2d xy = (map_from_vehicle * Eigen::Vector3d(p.x, p.y, p.z)).head<2>();
    if ((xy.array() < inner_min.array()).any() || (xy.array() > inner_max.array()).any()) {
      ground->labels[i] = PointLabel::kIgnored;
      --ground->num_obstacle;
    }
  }
}

uint64_t MixSeed(uint64_t seed, uint64_t counter) {
  // splitmix64 step: distinct, well-spread seeds per sampler call.
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (counter + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

struct VehicleDetector::Frame {
  double stamp_s = 0.0;
  Pose2 map_from_vehicle;
  Eigen::Vector2d viewpoint_map_m = Eigen::Vector2d::Zero();
  std::vector<ClusteredObject> objects;
  std::vector<std::vector<Eigen::Vector2d>> object_points_map;
  std::vector<Eigen::Vector2d> object_centroid_map;
  std::vector<double> object_radius_m;  // Largest distance of an object point from its centroid.
  std::optional<VirtualScan> virtual_scan;
  // Per object: a flat sliver near the AGV (FlatSliversInBlindZone).
  std::vector<bool> object_is_flat_sliver;
};

struct VehicleDetector::Track {
  int64_t id = 0;
  Pose2 pose_map;  // x, y: the filter's position
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();  // the filter's velocity
  ConstantVelocityFilter filter;
  bool confirmed = false;
  bool supported_this_scan = false;
  int misses = 0;
  int age_scans = 1;
  int support_points = 0;
  double last_innovation_mps = 0.0;
  int static_scans = 0;  // Consecutive scans without kept-up motion evidence.
};

VehicleDetector::VehicleDetector(const DetectorOptions& options)
    : options_(options),
      clusterer_(options.clustering),
      fitter_(options.virtual_scan.type, options.model, options.scaling_series) {}

VehicleDetector::~VehicleDetector() = default;

absl::StatusOr<std::unique_ptr<VehicleDetector>> VehicleDetector::Create(const DetectorOptions& options) {
  const absl::Status valid = ValidateOptions(options);
  if (!valid.ok()) return valid;
  return std::unique_ptr<VehicleDetector>(new VehicleDetector(options));
}

void VehicleDetector::Reset() {
  history_.clear();
  last_difference_.reset();
  tracks_.clear();
}

const VirtualScan* VehicleDetector::last_virtual_scan() const {
  return !history_.empty() && history_.back()->virtual_scan ? &*history_.back()->virtual_scan : nullptr;
}

const ScanDifference* VehicleDetector::last_difference() const {
  return last_difference_ ? &*last_difference_ : nullptr;
}

bool VehicleDetector::InKeepOutZone(const Pose2& pose_map) const {
  for (const KeepOutZone& zone : options_.keep_out_zones) {
    if (InsideRectangle(zone.center_map, 0.5 * zone.length_m + options_.keep_out_margin_m,
                        0.5 * zone.width_m + options_.keep_out_margin_m, Eigen::Vector2d(pose_map.x_m, pose_map.y_m))) {
      return true;
    }
  }
  return false;
}

uint64_t VehicleDetector::NextSeed() { return MixSeed(options_.seed, seed_counter_++); }

absl::Status VehicleDetector::ValidateScan(const PointCloud& cloud, const Rigid3& map_from_vehicle,
                                           double stamp_s) const {
  if (cloud.points.empty()) {
    return absl::InvalidArgumentError("the scan has no points; send a merged lidar scan with at least one point");
  }
  if (static_cast<int64_t>(cloud.points.size()) > options_.max_points_per_scan) {
    return absl::InvalidArgumentError(absl::StrCat("the scan has ", cloud.points.size(),
                                                   " points, more than max_points_per_scan = ",
                                                   options_.max_points_per_scan));
  }
  const float limit = static_cast<float>(options_.max_abs_coordinate_m);
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const CloudPoint& p = cloud.points[i];
    // One test per point for the common case; NaN fails every comparison.
    if (std::abs(p.x) <= limit && std::abs(p.y) <= limit && std::abs(p.z) <= limit) continue;
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      return absl::InvalidArgumentError(absl::StrCat("point ", i, " of the scan has a NaN or infinite coordinate"));
    }
    return absl::InvalidArgumentError(absl::StrCat("point ", i, " (", p.x, ", ", p.y, ", ", p.z,
                                                   ") is farther than max_abs_coordinate_m = ", limit,
                                                   " m from the vehicle"));
  }
  if (!map_from_vehicle.matrix().allFinite()) {
    return absl::InvalidArgumentError("map_from_vehicle has a NaN or infinite entry");
  }
  if (map_from_vehicle.translation().cwiseAbs().maxCoeff() > kMaxAbsPoseCoordinateM) {
    return absl::InvalidArgumentError(absl::StrCat(
        "map_from_vehicle puts the vehicle at (", map_from_vehicle.translation().x(), ", ",
        map_from_vehicle.translation().y(), ", ", map_from_vehicle.translation().z(), ") m, farther than ",
        kMaxAbsPoseCoordinateM, " m from the map origin on some axis; check the localisation"));
  }
  if (!std::isfinite(stamp_s)) return absl::InvalidArgumentError("the scan stamp is not finite");
  if (!history_.empty() && stamp_s <= history_.back()->stamp_s) {
    return absl::InvalidArgumentError(absl::StrCat("scan stamp ", stamp_s, " s is not after the previous scan's ",
                                                   history_.back()->stamp_s, " s; scans must come in time order"));
  }
  return absl::OkStatus();
}

absl::StatusOr<DetectionResult> VehicleDetector::ProcessScan(const PointCloud& cloud, const Pose2& map_from_vehicle,
                                                             double stamp_s) {
  if (!std::isfinite(map_from_vehicle.x_m) || !std::isfinite(map_from_vehicle.y_m) ||
      !std::isfinite(map_from_vehicle.yaw_rad)) {
    return absl::InvalidArgumentError("map_from_vehicle has a NaN or infinite field");
  }
  return ProcessScan(cloud, map_from_vehicle.ToRigid3(), stamp_s);
}

absl::StatusOr<DetectionResult> VehicleDetector::ProcessScan(const PointCloud& cloud, const Rigid3& map_from_vehicle,
                                                             double stamp_s) {
  const absl::Status valid = ValidateScan(cloud, map_from_vehicle, stamp_s);
  if (!valid.ok()) return valid;

  DetectionResult result;
  result.stamp_s = stamp_s;
  ScanStatistics& statistics = result.statistics;
  statistics.points = static_cast<int>(cloud.points.size());

  const absl::Status segmented = SegmentGround(cloud, options_.ground, &ground_);
  if (!segmented.ok()) return segmented;
  const GroundSegmentation* ground = &ground_;
  statistics.ground_points = ground->num_ground;
  statistics.obstacle_points = ground->num_obstacle;

  auto frame = std::make_unique<Frame>();
  frame->stamp_s = stamp_s;
  frame->map_from_vehicle = ToPose2(map_from_vehicle);
  const Eigen::Vector3d viewpoint =
      map_from_vehicle * Eigen::Vector3d(options_.viewpoint_in_vehicle_m.x(), options_.viewpoint_in_vehicle_m.y(), 0);
  frame->viewpoint_map_m = viewpoint.head<2>();
  if (options_.floor.has_value()) {
    IgnoreReturnsOutsideFloor(cloud, map_from_vehicle, *options_.floor, options_.floor_edge_margin_m, &ground_);
    statistics.obstacle_points = ground->num_obstacle;
  }
  frame->objects = clusterer_.Cluster(cloud, *ground);
  statistics.objects = static_cast<int>(frame->objects.size());
  for (const ClusteredObject& object : frame->objects) {
    std::vector<Eigen::Vector2d> points;
    points.reserve(object.point_indices.size());
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (int index : object.point_indices) {
      const CloudPoint& p = cloud.points[index];
      const Eigen::Vector2d xy = (map_from_vehicle * Eigen::Vector3d(p.x, p.y, p.z)).head<2>();
      points.push_back(xy);
      sum += xy;
    }
    const Eigen::Vector2d centroid = sum / static_cast<double>(points.size());
    double radius = 0.0;
    for (const auto& p : points) radius = std::max(radius, (p - centroid).squaredNorm());
    frame->object_points_map.push_back(std::move(points));
    frame->object_centroid_map.push_back(centroid);
    frame->object_radius_m.push_back(std::sqrt(radius));
  }
  absl::StatusOr<VirtualScan> scan =
      VirtualScan::Build(cloud, *ground, frame->objects, options_.virtual_scan, options_.differencing.lidar_height_m,
                         recycled_scan_ ? &*recycled_scan_ : nullptr);
  recycled_scan_.reset();
  if (!scan.ok()) return scan.status();
  frame->virtual_scan.emplace(std::move(*scan));
  frame->object_is_flat_sliver = FlatSliversInBlindZone(frame->objects, *ground, *frame->virtual_scan);

  const MotionOptions& mo = options_.motion;
  if (!history_.empty() && stamp_s - history_.back()->stamp_s > mo.max_scan_interval_s) {
    history_.clear();
    tracks_.clear();
  }
  last_difference_.reset();
  if (!history_.empty()) {
    const Frame* evidence_reference =
        mo.track_evidence_interval_s > 0.0 ? NewestAtLeast(stamp_s, mo.track_evidence_interval_s) : nullptr;
    UpdateTracks(*frame, evidence_reference, stamp_s - history_.back()->stamp_s, &statistics);
  }
  const Frame* reference = NewestAtLeast(stamp_s, mo.min_difference_interval_s);
  if (reference != nullptr) {
    absl::StatusOr<ScanDifference> difference =
        DifferenceScans(*reference->virtual_scan, reference->map_from_vehicle, *frame->virtual_scan,
                        frame->map_from_vehicle, static_cast<int>(frame->objects.size()), options_.differencing);
    if (!difference.ok()) return difference.status();
    statistics.new_bins = difference->CountOf(ChangeType::kNew);
    statistics.vanished_bins = difference->CountOf(ChangeType::kVanished);
    statistics.newly_free_bins = difference->CountOf(ChangeType::kNewlyFree);
    statistics.newly_occluded_bins = difference->CountOf(ChangeType::kNewlyOccluded);
    statistics.dynamic_candidates = static_cast<int>(difference->dynamic_candidates.size());
    DetectCandidates(*reference, *frame, *difference, stamp_s - reference->stamp_s, mo.max_speed_mps,
                     kExplainedMarginM, &statistics);
    // Slow vehicles: the same against an older scan, for the objects that were no candidate against the
    // first reference (those were judged there) and that no track explains yet.
    const bool slow_turn = scans_processed_ % kSlowDifferenceEveryScans == 0;
    const Frame* slow_reference = mo.slow_difference_interval_s > 0.0 && slow_turn
                                      ? NewestAtLeast(stamp_s, mo.slow_difference_interval_s)
                                      : nullptr;
    if (slow_reference != nullptr && slow_reference != reference) {
      // Over a second the AGV moves far enough that low static objects (pallet stacks, clutter) show parts
      // the older scan could not see past the objects in front of them; the shadow test keeps those from
      // counting as new. The first differencing goes without it: there the far end of a truck driving away
      // is often its only new bins, and they lie in the shadow the truck itself cast in the reference.
      DifferencingOptions slow_differencing = options_.differencing;
      slow_differencing.shadow_test = true;
      absl::StatusOr<ScanDifference> slow_difference =
          DifferenceScans(*slow_reference->virtual_scan, slow_reference->map_from_vehicle, *frame->virtual_scan,
                          frame->map_from_vehicle, static_cast<int>(frame->objects.size()), slow_differencing);
      if (!slow_difference.ok()) return slow_difference.status();
      const std::vector<int>& judged = difference->dynamic_candidates;  // ascending
      std::vector<int>& slow_candidates = slow_difference->dynamic_candidates;
      slow_candidates.erase(
          std::remove_if(slow_candidates.begin(), slow_candidates.end(),
                         [&judged](int o) { return std::binary_search(judged.begin(), judged.end(), o); }),
          slow_candidates.end());
      DetectCandidates(*slow_reference, *frame, *slow_difference, stamp_s - slow_reference->stamp_s,
                       mo.slow_max_speed_mps, kSlowExplainedMarginM, &statistics);
    }
    last_difference_ = std::move(*difference);
  }

  const MeasurementModelOptions& m = options_.model;
  for (const Track& track : tracks_) {
    if (track.confirmed) {
      ++statistics.confirmed_tracks;
    } else {
      ++statistics.tentative_tracks;
    }
    if (!track.confirmed || !track.supported_this_scan) continue;
    const double speed = track.velocity_mps.norm();
    if (speed < options_.motion.min_speed_mps) continue;
    DynamicVehicle vehicle;
    vehicle.id = track.id;
    vehicle.pose_map = track.pose_map;
    const double velocity_direction_rad = std::atan2(track.velocity_mps.y(), track.velocity_mps.x());
    vehicle.pose_map.yaw_rad = AlignHeading(track.pose_map.yaw_rad, velocity_direction_rad);
    // Reported only: the track keeps the fitted centre, which its next search starts from.
    const ScanEvidence around = Gather(*frame, Eigen::Vector2d(track.pose_map.x_m, track.pose_map.y_m),
                                       0.5 * Diagonal(m) + m.surface_thickness_m);
    vehicle.pose_map = CentreOfFeasibleSlide(vehicle.pose_map, around.points_map_m, *frame->virtual_scan,
                                             frame->map_from_vehicle, m, options_.differencing);
    const HeadedRectangle headed =
        HeadAlongVelocity(vehicle.pose_map.yaw_rad, m.length_m, m.width_m, velocity_direction_rad);
    vehicle.pose_map.yaw_rad = headed.yaw_rad;
    // Vehicles do not drive sideways: the track's velocity across the heading is the fit sliding along a face.
    const Eigen::Vector2d heading(std::cos(headed.yaw_rad), std::sin(headed.yaw_rad));
    vehicle.velocity_map_mps = track.velocity_mps.dot(heading) * heading;
    vehicle.length_m = headed.length_m;
    vehicle.width_m = headed.width_m;
    // ConfidenceOf: more support points and a smaller velocity innovation give more confidence.
    vehicle.confidence = (1.0 - std::exp(-track.support_points / kConfidenceSupportScale)) *
                         std::exp(-track.last_innovation_mps / options_.motion.max_velocity_change_mps);
    vehicle.age_scans = track.age_scans;
    result.vehicles.push_back(vehicle);
  }
  history_.push_back(std::move(frame));
  ++scans_processed_;
  // Keep what a later reference search can use: scans younger than the longer interval plus one older.
  const double kept_interval_s =
      std::max({mo.min_difference_interval_s, mo.track_evidence_interval_s, mo.slow_difference_interval_s});
  while (history_.size() > 1 &&
         (history_.size() > kMaxHistoryScans || stamp_s - history_[1]->stamp_s >= kept_interval_s)) {
    recycled_scan_ = std::move(history_.front()->virtual_scan);
    history_.pop_front();
  }
  return result;
}

const VehicleDetector::Frame* VehicleDetector::NewestAtLeast(double stamp_s, double interval_s) const {
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    if (stamp_s - (*it)->stamp_s >= interval_s) return it->get();
  }
  return nullptr;
}

double VehicleDetector::NewlyOccupiedFraction(const std::vector<Eigen::Vector2d>& points_map, const Pose2& pose,
                                              const Frame& reference, int* inside) const {
  const MeasurementModelOptions& m = options_.model;
  const double hx = 0.5 * (m.length_m + m.surface_thickness_m);
  const double hy = 0.5 * (m.width_m + m.surface_thickness_m);
  const Pose2 reference_from_map = reference.map_from_vehicle.Inverse();
  int on_vehicle = 0;
  int newly_occupied = 0;
  for (const Eigen::Vector2d& p : points_map) {
    if (!InsideRectangle(pose, hx, hy, p)) continue;
    ++on_vehicle;
    if (IsObservedFree(*reference.virtual_scan, reference_from_map.Apply(p), options_.differencing)) {
      ++newly_occupied;
    }
  }
  *inside = on_vehicle;
  return on_vehicle > 0 ? static_cast<double>(newly_occupied) / on_vehicle : 0.0;
}

ScanEvidence VehicleDetector::Gather(const Frame& frame, const Eigen::Vector2d& center_map, double radius_m,
                                     int max_points) const {
  ScanEvidence evidence;
  evidence.viewpoint_map_m = frame.viewpoint_map_m;
  evidence.virtual_scan = frame.virtual_scan ? &*frame.virtual_scan : nullptr;
  evidence.map_from_vehicle = frame.map_from_vehicle;
  const double radius_squared = radius_m * radius_m;
  for (size_t o = 0; o < frame.objects.size(); ++o) {
    if ((frame.object_centroid_map[o] - center_map).norm() > radius_m + frame.object_radius_m[o]) continue;
    if (frame.objects[o].extent_m.sizes().norm() > options_.max_object_extent_m) continue;
    if (frame.object_is_flat_sliver[o]) continue;
    for (const Eigen::Vector2d& p : frame.object_points_map[o]) {
      if ((p - center_map).squaredNorm() <= radius_squared) evidence.points_map_m.push_back(p);
    }
  }
  ThinPoints(max_points > 0 ? std::min(max_points, options_.model.max_points) : options_.model.max_points,
             &evidence.points_map_m);
  return evidence;
}

void VehicleDetector::UpdateTracks(const Frame& current, const Frame* evidence_reference, double dt_s,
                                   ScanStatistics* statistics) {
  const MeasurementModelOptions& m = options_.model;
  const TrackerOptions& t = options_.tracker;
  std::vector<Track> kept;
  const ConstantVelocityNoise noise{t.acceleration_noise_mps2};
  for (Track& track : tracks_) {
    track.supported_this_scan = false;
    const Eigen::Vector2d previous(track.pose_map.x_m, track.pose_map.y_m);
    track.filter.Predict(dt_s, noise);
    const Eigen::Vector2d predicted = track.filter.position();
    const double search = t.search_half_extent_m + (track.confirmed ? 0.0 : options_.motion.max_velocity_change_mps * dt_s);
    const ScanEvidence evidence = Gather(current, predicted,
                                         0.5 * Diagonal(m) + m.outside_margin_m + m.surface_thickness_m + search,
                                         kTrackUpdateMaxPoints);
    const VehicleFit fit =
        fitter_.Fit(evidence, Pose2{predicted.x(), predicted.y(), track.pose_map.yaw_rad},
                    Eigen::Vector3d(search, search, t.search_half_extent_yaw_rad), NextSeed(), kTrackUpdateStages,
                    kTrackUpdateParticles, kTrackUpdateFirstStageMultiplier);
    const bool supported = fit.support_points >= t.min_support_points && fit.log_likelihood > 0.0 &&
                           fit.log_likelihood >= t.min_score_per_point * fit.support_points;
    ++track.age_scans;
    if (!supported) {
      if (!track.confirmed) {
        ++statistics->rejected_by_consistency;
        continue;
      }
      if (++track.misses > t.max_misses) continue;
      track.pose_map.x_m = predicted.x();
      track.pose_map.y_m = predicted.y();
      kept.push_back(track);
      continue;
    }
    const Eigen::Vector2d fitted(fit.pose_map.x_m, fit.pose_map.y_m);
    // The raw scan-to-scan velocity: the motion consistency test of a tentative track, and the confidence.
    const Eigen::Vector2d measured = (fitted - previous) / dt_s;
    track.last_innovation_mps = (measured - track.velocity_mps).norm();
    if (!track.confirmed) {
      if (track.last_innovation_mps > options_.motion.max_velocity_change_mps) {
        ++statistics->rejected_by_consistency;
        continue;
      }
      track.confirmed = true;
    }
    track.filter.Update(fitted, FittedCentreCovariance(fit.pose_map, evidence.points_map_m, m, t.position_noise_m));
    track.velocity_mps = track.filter.velocity();
    // Keep the yaw continuous with the track (the fit searched only near it).
    track.pose_map = Pose2{track.filter.position().x(), track.filter.position().y(),
                           track.pose_map.yaw_rad + WrapAngleRad(fit.pose_map.yaw_rad - track.pose_map.yaw_rad)};
    track.pose_map.yaw_rad = WrapAngleRad(track.pose_map.yaw_rad);
    track.misses = 0;
    track.support_points = fit.support_points;
    if (InKeepOutZone(track.pose_map)) {
      ++statistics->rejected_by_keep_out;
      continue;
    }
    if (track.confirmed && evidence_reference != nullptr) {
      int inside = 0;
      const double fraction = NewlyOccupiedFraction(evidence.points_map_m, track.pose_map, *evidence_reference,
                                                    &inside);
      track.static_scans = fraction >= options_.motion.min_newly_occupied_fraction ? 0 : track.static_scans + 1;
      if (track.static_scans > options_.motion.max_static_track_scans) {
        ++statistics->dropped_as_static;
        continue;
      }
    }
    track.supported_this_scan = true;
    kept.push_back(track);
  }
  // Two tracks on one vehicle: keep the older (lower id, it was born first).
  std::sort(kept.begin(), kept.end(), [](const Track& a, const Track& b) { return a.id < b.id; });
  std::vector<TrackFootprint> footprints;
  footprints.reserve(kept.size());
  for (const Track& track : kept) footprints.push_back({track.pose_map, track.velocity_mps, track.confirmed, track.support_points});
  const std::vector<bool> duplicate = FindDuplicateTracks(footprints, m.length_m, m.width_m);
  std::vector<Track> unique;
  for (size_t i = 0; i < kept.size(); ++i) {
    if (!duplicate[i]) unique.push_back(std::move(kept[i]));
  }
  tracks_ = std::move(unique);
}

void VehicleDetector::DetectCandidates(const Frame& previous, const Frame& current, const ScanDifference& difference,
                                       double dt_s, double max_speed_mps, double explained_margin_m,
                                       ScanStatistics* statistics) {
  const MeasurementModelOptions& m = options_.model;
  const MotionOptions& mo = options_.motion;
  const TrackerOptions& t = options_.tracker;
  const double half_diagonal = 0.5 * Diagonal(m);
  for (int o : difference.dynamic_candidates) {
    const ClusteredObject& object = current.objects[o];
    if (object.extent_m.sizes().norm() > options_.max_object_extent_m ||
        current.object_is_flat_sliver[o] ||
        static_cast<int>(object.point_indices.size()) < options_.differencing.min_object_points) {
      continue;
    }
    const Eigen::Vector2d centroid = current.object_centroid_map[o];
    bool explained = false;
    for (const Track& track : tracks_) {
      if (InsideRectangle(track.pose_map, 0.5 * m.length_m + explained_margin_m, 0.5 * m.width_m + explained_margin_m,
                          centroid)) {
        explained = true;
        break;
      }
    }
    if (explained) continue;

    const ScanEvidence evidence = Gather(current, centroid, half_diagonal + current.object_radius_m[o] +
                                                                m.outside_margin_m + m.surface_thickness_m);
    std::vector<Eigen::Vector2d> cluster = current.object_points_map[o];
    ThinPoints(m.max_points, &cluster);
    // Motion evidence, cheap part first: some of the object must lie where the reference scan had nothing.
    const Pose2 previous_from_map = previous.map_from_vehicle.Inverse();
    int cluster_unoccupied = 0;
    for (const Eigen::Vector2d& p : cluster) {
      if (IsObservedFree(*previous.virtual_scan, previous_from_map.Apply(p), options_.differencing)) {
        ++cluster_unoccupied;
      }
    }
    if (cluster_unoccupied < mo.min_newly_occupied_fraction * cluster.size()) {
      ++statistics->rejected_by_motion_evidence;
      continue;
    }
    if (statistics->candidate_fits >= kMaxCandidateFitsPerScan) {
      ++statistics->candidates_over_fit_limit;
      continue;
    }
    VehicleFit fit = fitter_.FitCluster(evidence, cluster, NextSeed());
    const double reach_xy = 0.5 * std::max(m.length_m, m.width_m) + kExplainedMarginM;
    ++statistics->candidate_fits;
    if (InKeepOutZone(fit.pose_map)) {
      ++statistics->rejected_by_keep_out;
      continue;
    }
    if (fit.support_points < t.min_support_points || fit.log_likelihood <= 0.0 ||
        fit.log_likelihood < t.min_score_per_point * fit.support_points) {
      continue;
    }

    // A rectangle seen from one face only is ambiguous by 90 degrees for the measurement model: keep the
    // rotated fit as a second hypothesis when it explains the points almost as well.
    std::vector<VehicleFit> hypotheses = {fit};
    const VehicleFit rotated =
        fitter_.Fit(evidence, Pose2{fit.pose_map.x_m, fit.pose_map.y_m, fit.pose_map.yaw_rad + 0.5 * M_PI},
                    Eigen::Vector3d(reach_xy, reach_xy, kSidewaysMotionRad), NextSeed(), 0, 0,
                    kRotatedFitFirstStageMultiplier);
    if (rotated.log_likelihood >= kAmbiguousFitScoreRatio * fit.log_likelihood) hypotheses.push_back(rotated);

    // Velocity: where was each hypothesis in the reference scan? Vehicles do not drive sideways, so a
    // hypothesis whose velocity runs along its length wins over one whose velocity runs across it.
    const double reach = max_speed_mps * dt_s;
    struct Motion {
      VehicleFit fit;
      ScanEvidence before;
      ScalingSeriesResult search;
      Eigen::Vector2d velocity;
      bool aligned;
    };
    std::optional<Motion> chosen;
    for (const VehicleFit& hypothesis : hypotheses) {
      Motion motion{hypothesis,
                    Gather(previous, Eigen::Vector2d(hypothesis.pose_map.x_m, hypothesis.pose_map.y_m),
                           half_diagonal + m.outside_margin_m + m.surface_thickness_m + reach),
                    {}, Eigen::Vector2d::Zero(), false};
      const VehicleMeasurementModel& model = fitter_.model();
      const Pose2 pose = hypothesis.pose_map;
      auto score = [&](const Eigen::Vector3d& d) {
        return model.LogLikelihood(Pose2{pose.x_m - d.x(), pose.y_m - d.y(), pose.yaw_rad - d.z()}, motion.before);
      };
      motion.search = MaximizeByScalingSeries(score, Eigen::Vector3d::Zero(),
                                              Eigen::Vector3d(reach, reach, mo.max_yaw_rate_radps * dt_s),
                                              options_.scaling_series, NextSeed(), mo.velocity_stages,
                                              mo.velocity_particles_per_stage);
      motion.velocity = motion.search.best.head<2>() / dt_s;
      const double heading = std::atan2(motion.velocity.y(), motion.velocity.x());
      motion.aligned = std::abs(WrapAngleRad(2.0 * (pose.yaw_rad - heading))) / 2.0 <= kSidewaysMotionRad;
      if (!chosen || (motion.aligned && !chosen->aligned)) chosen = std::move(motion);
    }
    fit = chosen->fit;
    const ScanEvidence& before = chosen->before;
    const ScalingSeriesResult& motion = chosen->search;
    const Eigen::Vector2d velocity = chosen->velocity;

    // Motion evidence.
    int on_vehicle = 0;
    const double newly_occupied_fraction = NewlyOccupiedFraction(evidence.points_map_m, fit.pose_map, previous,
                                                                 &on_vehicle);
    const double static_score = fitter_.model().LogLikelihood(fit.pose_map, before);
    const bool moving = velocity.norm() >= mo.min_speed_mps &&
                        static_score <= mo.max_static_score_ratio * motion.best_log_likelihood;
    const bool was_there = motion.best_log_likelihood > 0.0 &&
                           motion.best_log_likelihood >= mo.min_previous_score_ratio * fit.log_likelihood;
    const bool entered_new_space = on_vehicle > 0 && newly_occupied_fraction >= mo.min_newly_occupied_fraction;
    if (!moving || !was_there || !entered_new_space) {
      ++statistics->rejected_by_motion_evidence;
      continue;
    }
    Track track;
    track.id = next_track_id_++;
    track.pose_map = fit.pose_map;
    track.pose_map.yaw_rad = AlignHeading(fit.pose_map.yaw_rad, std::atan2(velocity.y(), velocity.x()));
    track.velocity_mps = velocity;
    // Both the fit and its match in the reference scan slide along the slack the points leave.
    const Eigen::Matrix2d position_covariance =
        FittedCentreCovariance(fit.pose_map, evidence.points_map_m, m, t.position_noise_m);
    const Eigen::Matrix2d slack_covariance =
        position_covariance - Eigen::Matrix2d::Identity() * (t.position_noise_m * t.position_noise_m);
    const Eigen::Matrix2d velocity_covariance =
        Eigen::Matrix2d::Identity() * (t.birth_velocity_sigma_mps * t.birth_velocity_sigma_mps) +
        2.0 * slack_covariance / (dt_s * dt_s);
    track.filter = ConstantVelocityFilter(Eigen::Vector2d(fit.pose_map.x_m, fit.pose_map.y_m), velocity,
                                          position_covariance, velocity_covariance);
    track.support_points = fit.support_points;
    track.supported_this_scan = true;
    tracks_.push_back(track);
  }
}

}  // namespace rackscan::vehicle_detection
