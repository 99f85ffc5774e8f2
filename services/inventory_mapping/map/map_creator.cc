#include "services/inventory_mapping/map/map_creator.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/passthrough.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <iterator>
#include <map>
#include <numeric>
#include <set>
#include <system_error>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "services/inventory_mapping/map/plane_ransac.h"
#include "services/inventory_mapping/map/statistical_outlier_removal.h"

namespace rackscan::mapping {
namespace {

// Frames between two sweeps of the remembered (vehicle, track) pairs (MapCreator::Impl::ForgetStaleTrackKeys).
constexpr int kFramesPerTrackKeySweep = 100;

constexpr double kDegToRad = M_PI / 180.0;
// Box faces are at right angles: face normal yaws vote modulo 90 degrees, i.e. on the 4th harmonic.
constexpr double kYawVoteHarmonic = 4.0;
// A rotation is accepted as rigid when ||R^T R - I|| and |det R - 1| stay below this (poses often come
// through float32 messages).
constexpr double kRigidTolerance = 1e-4;
// Below this the squared norm of a vector is treated as zero (yaw votes, view rays).
constexpr double kTinySquaredNorm = 1e-18;

using CloudXYZ = pcl::PointCloud<pcl::PointXYZ>;

bool IsRigid(const Rigid3& transform) { return IsFiniteRigid(transform, kRigidTolerance); }

// ---- Floor-plane geometry of yaw-only cuboids --------------------------------------------------------

using Polygon = std::vector<Eigen::Vector2d>;

// Counter-clockwise corners of the cuboid's footprint.
Polygon Footprint(const Cuboid& cuboid) {
  const Eigen::Vector2d center = cuboid.center_m.head<2>();
  const Eigen::Vector2d u(std::cos(cuboid.yaw_rad), std::sin(cuboid.yaw_rad));
  const Eigen::Vector2d v(-u.y(), u.x());
  const double half_x = 0.5 * cuboid.size_m.x();
  const double half_y = 0.5 * cuboid.size_m.y();
  return {center - half_x * u - half_y * v, center + half_x * u - half_y * v, center + half_x * u + half_y * v,
          center - half_x * u + half_y * v};
}

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double PolygonArea(const Polygon& polygon) {
  double twice_area = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    twice_area += Cross(polygon[i], polygon[(i + 1) % polygon.size()]);
  }
  return 0.5 * std::abs(twice_area);
}

// Sutherland-Hodgman: the part of `subject` inside the convex counter-clockwise polygon `clip`.
Polygon ClipConvex(Polygon subject, const Polygon& clip) {
  for (size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const Eigen::Vector2d& a = clip[i];
    const Eigen::Vector2d& b = clip[(i + 1) % clip.size()];
    const Eigen::Vector2d edge = b - a;
    Polygon output;
    output.reserve(subject.size() + 2);
    for (size_t j = 0; j < subject.size(); ++j) {
      const Eigen::Vector2d& p = subject[j];
      const Eigen::Vector2d& q = subject[(j + 1) % subject.size()];
      const double side_p = Cross(edge, p - a);
      const double side_q = Cross(edge, q - a);
      if (side_p >= 0.0) output.push_back(p);
      if ((side_p >= 0.0) != (side_q >= 0.0)) {
        const double t = side_p / (side_p - side_q);
        output.push_back(p + t * (q - p));
      }
    }
    subject = std::move(output);
  }
  return subject;
}

double Volume(const Cuboid& cuboid) { return cuboid.size_m.prod(); }

// Overlap volume over the smaller volume, 0..1.
double OverlapFraction(const Cuboid& a, const Cuboid& b) {
  const double smaller = std::min(Volume(a), Volume(b));
  if (smaller <= 0.0) return 0.0;
  return CuboidOverlapVolume(a, b) / smaller;
}

// ---- Cuboid fit --------------------------------------------------------------------------------------

double YawFromVotes(const Eigen::Vector2d& votes) {
  if (votes.squaredNorm() < kTinySquaredNorm) return 0.0;
  return std::atan2(votes.y(), votes.x()) / kYawVoteHarmonic;
}

Eigen::Vector2d YawVote(double yaw_rad, double weight) {
  return weight * Eigen::Vector2d(std::cos(kYawVoteHarmonic * yaw_rad), std::sin(kYawVoteHarmonic * yaw_rad));
}

// The extent of points in the floor-plane frame of yaw_rad (x along the yaw, y across it) and in z.
struct FrameExtent {
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d high = -Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
};

FrameExtent ExtentInFrame(const std::vector<Eigen::Vector3f>& points, double yaw_rad) {
  const Eigen::Vector2d u(std::cos(yaw_rad), std::sin(yaw_rad));
  const Eigen::Vector2d v(-u.y(), u.x());
  FrameExtent extent;
  for (const Eigen::Vector3f& point : points) {
    const Eigen::Vector2d xy = point.head<2>().cast<double>();
    const Eigen::Vector3d local(xy.dot(u), xy.dot(v), point.z());
    extent.low = extent.low.cwiseMin(local);
    extent.high = extent.high.cwiseMax(local);
  }
  return extent;
}

// The floor-plane axes of the frame of yaw_rad relative to a face whose outward normal has yaw face_yaw_rad:
// `normal` is the axis (0 = x, 1 = y) nearest the normal, `across` the other, and `outward` the sign of the
// normal along `normal`.
struct FaceAxes {
  int normal = 0;
  int across = 1;
  double outward = 1.0;
};

FaceAxes FaceAxesInFrame(double face_yaw_rad, double yaw_rad) {
  const double along_x = std::cos(face_yaw_rad - yaw_rad);
  const double along_y = std::sin(face_yaw_rad - yaw_rad);
  FaceAxes axes;
  axes.normal = std::abs(along_x) >= std::abs(along_y) ? 0 : 1;
  axes.across = 1 - axes.normal;
  axes.outward = (axes.normal == 0 ? along_x : along_y) >= 0.0 ? 1.0 : -1.0;
  return axes;
}

// Extends [low, high] to at least min_size, away from the viewpoint coordinate `view`: the far side moves
// when the viewpoint is outside the interval, both sides when it is inside.
void ExtendAway(double view, double min_size, double* low, double* high) {
  const double deficit = min_size - (*high - *low);
  if (deficit <= 0.0) return;
  if (view <= *low) {
    *high += deficit;
  } else if (view >= *high) {
    *low -= deficit;
  } else {
    *low -= 0.5 * deficit;
    *high += 0.5 * deficit;
  }
}

// The box with the given yaw that encloses the points, each dimension extended to min_size away from the
// viewpoint (world frame), and the floor-plane axis closest to the face normal (yaw face_yaw_rad) to at least
// min_depth_m. `points` must not be empty.
Cuboid FitCuboid(const std::vector<Eigen::Vector3f>& points, double yaw_rad, const Eigen::Vector3d& viewpoint,
                 double min_size_m, double face_yaw_rad, double min_depth_m) {
  const Eigen::Vector2d u(std::cos(yaw_rad), std::sin(yaw_rad));
  const Eigen::Vector2d v(-u.y(), u.x());
  const FrameExtent extent = ExtentInFrame(points, yaw_rad);
  Eigen::Vector3d low = extent.low;
  Eigen::Vector3d high = extent.high;
  const Eigen::Vector2d view_xy = viewpoint.head<2>();
  const Eigen::Vector3d view_local(view_xy.dot(u), view_xy.dot(v), viewpoint.z());
  const int depth_axis = std::abs(std::cos(face_yaw_rad - yaw_rad)) >= std::abs(std::sin(face_yaw_rad - yaw_rad)) ? 0 : 1;
  for (int axis = 0; axis < 3; ++axis) {
    const double min_extent_m = axis == depth_axis ? std::max(min_size_m, min_depth_m) : min_size_m;
    ExtendAway(view_local[axis], min_extent_m, &low[axis], &high[axis]);
  }
  const Eigen::Vector3d center_local = 0.5 * (low + high);
  Cuboid cuboid;
  cuboid.center_m.head<2>() = center_local.x() * u + center_local.y() * v;
  cuboid.center_m.z() = center_local.z();
  cuboid.size_m = high - low;
  cuboid.yaw_rad = yaw_rad;
  return cuboid;
}

std::vector<Eigen::Vector3f> Voxelize(const std::vector<Eigen::Vector3f>& points, double voxel_size_m) {
  CloudXYZ::Ptr cloud(new CloudXYZ);
  cloud->reserve(points.size());
  for (const Eigen::Vector3f& point : points) cloud->push_back(pcl::PointXYZ(point.x(), point.y(), point.z()));
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  const float leaf = static_cast<float>(voxel_size_m);
  grid.setLeafSize(leaf, leaf, leaf);
  CloudXYZ filtered;
  grid.filter(filtered);
  std::vector<Eigen::Vector3f> result;
  result.reserve(filtered.size());
  for (const pcl::PointXYZ& point : filtered) result.emplace_back(point.x, point.y, point.z);
  return result;
}

template <typename T>
void InsertSorted(const T& value, std::vector<T>* values) {
  auto it = std::lower_bound(values->begin(), values->end(), value);
  if (it == values->end() || !(*it == value)) values->insert(it, value);
}

// One track after filtering, in the world frame, ready for the overlap test.
struct Detection {
  TrackKey key;
  double confidence = 0.0;
  bool uncertain_in_detection = false;
  uint32_t position_issues = 0;
  std::vector<Eigen::Vector3f> points_world;  // plane inliers
  double face_yaw_rad = 0.0;                  // yaw of the plane normal in the world
  Cuboid cuboid;
  bool certain() const { return !uncertain_in_detection && position_issues == 0; }
};

// Intersection over union of the intervals [a_low, a_high] and [b_low, b_high]; 0 when either is empty.
double IntervalIou(double a_low, double a_high, double b_low, double b_high) {
  const double intersection = std::min(a_high, b_high) - std::max(a_low, b_low);
  const double united = std::max(a_high, b_high) - std::min(a_low, b_low);
  return intersection > 0.0 && united > 0.0 ? intersection / united : 0.0;
}

// The overlap of two intervals over the shorter one: 1 when one holds the other, 0 when they do not overlap.
double IntervalOverlapOfShorter(double a_low, double a_high, double b_low, double b_high) {
  const double intersection = std::min(a_high, b_high) - std::max(a_low, b_low);
  const double shorter = std::min(a_high - a_low, b_high - b_low);
  return intersection > 0.0 && shorter > 0.0 ? intersection / shorter : 0.0;
}

// One plane of a track's points: indices into the cloud it was fitted to and the unit normal (camera frame,
// pointing to the camera's side of the plane).
struct FittedPlane {
  std::vector<int> indices;
  Eigen::Vector3d normal_camera = Eigen::Vector3d::Zero();
};

// The RANSAC plane of the points of `cloud` listed in `candidates` (indices into cloud); false when the fit
// keeps fewer than min_points inliers or returns a degenerate normal.
bool FitPlane(const CloudXYZ::ConstPtr& cloud, const std::vector<int>& candidates, const MapCreatorOptions& options,
              FittedPlane* plane) {
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  FitRansacPlane(cloud, candidates, options.plane_inlier_distance_m, options.plane_max_iterations, &inliers,
                 &coefficients);
  if (static_cast<int>(inliers.indices.size()) < options.min_points || coefficients.values.size() != 4) return false;
  Eigen::Vector3d normal(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  const double norm = normal.norm();
  if (!std::isfinite(norm) || norm * norm < kTinySquaredNorm) return false;
  normal /= norm;
  if (coefficients.values[3] < 0.0f) normal = -normal;  // n . p + d = 0 with d > 0 has the origin on the n side
  plane->indices = std::move(inliers.indices);
  plane->normal_camera = normal;
  return true;
}

// The spread of `values` between its 5th and 95th percentiles (reorders them). 0 when empty.
double RobustExtent(std::vector<double>* values) {
  if (values->empty()) return 0.0;
  constexpr double kLowQuantile = 0.05;
  constexpr double kHighQuantile = 0.95;
  const auto at = [values](double quantile) {
    const size_t k = static_cast<size_t>(std::lround(quantile * static_cast<double>(values->size() - 1)));
    std::nth_element(values->begin(), values->begin() + static_cast<std::ptrdiff_t>(k), values->end());
    return (*values)[k];
  };
  const double low = at(kLowQuantile);
  return at(kHighQuantile) - low;
}

// Width (along the horizontal in-plane axis) and height (world z) of a plane's inliers, robust extents.
Eigen::Vector2d FaceSizeM(const CloudXYZ& cloud, const FittedPlane& plane, const Rigid3& world_from_camera) {
  const Eigen::Vector3d normal_world = world_from_camera.linear() * plane.normal_camera;
  const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(normal_world).normalized();
  std::vector<double> horizontal;
  std::vector<double> vertical;
  horizontal.reserve(plane.indices.size());
  vertical.reserve(plane.indices.size());
  for (const int index : plane.indices) {
    const Eigen::Vector3d world = world_from_camera * cloud.points[index].getVector3fMap().cast<double>();
    horizontal.push_back(world.dot(across));
    vertical.push_back(world.z());
  }
  return Eigen::Vector2d(RobustExtent(&horizontal), RobustExtent(&vertical));
}

// How many of the `candidates` lie more than margin_m (world z) below the lowest of `face` (both index
// `cloud`, camera frame).
size_t CountBelowFace(const CloudXYZ& cloud, const std::vector<int>& candidates, const std::vector<int>& face,
                      const Rigid3& world_from_camera, double margin_m) {
  const Eigen::Vector3d up_in_camera = world_from_camera.linear().row(2).transpose();
  const auto height = [&](int index) { return up_in_camera.dot(cloud.points[index].getVector3fMap().cast<double>()); };
  double face_low = std::numeric_limits<double>::infinity();
  for (const int index : face) face_low = std::min(face_low, height(index));
  size_t below = 0;
  for (const int index : candidates) below += height(index) < face_low - margin_m ? 1 : 0;
  return below;
}

// What rises behind a face: of the `candidates`, the points at most max_setback_m behind the face (away from
// the camera, beyond margin_m) and more than margin_m above its highest inlier, and how far the highest of
// them is above that inlier (metres; 0 when there are none). Both index `cloud`; `centroid_camera` is the mean
// of the face's inliers; camera frame.
struct RisingBehind {
  size_t points = 0;
  double rise_m = 0.0;
};
RisingBehind PointsRisingBehind(const CloudXYZ& cloud, const std::vector<int>& candidates, const FittedPlane& face,
                                const Eigen::Vector3d& centroid_camera, const Rigid3& world_from_camera,
                                double margin_m, double max_setback_m) {
  const Eigen::Vector3d up_in_camera = world_from_camera.linear().row(2).transpose();
  const auto point = [&cloud](int index) { return cloud.points[index].getVector3fMap().cast<double>(); };
  double face_high = -std::numeric_limits<double>::infinity();
  for (const int index : face.indices) face_high = std::max(face_high, up_in_camera.dot(point(index)));
  RisingBehind rising;
  for (const int index : candidates) {
    const Eigen::Vector3d p = point(index);
    const double rise = up_in_camera.dot(p) - face_high;
    const double setback = -face.normal_camera.dot(p - centroid_camera);  // the normal points to the camera
    if (rise <= margin_m || setback <= margin_m || setback > max_setback_m) continue;
    ++rising.points;
    rising.rise_m = std::max(rising.rise_m, rise);
  }
  return rising;
}

}  // namespace

double CuboidOverlapVolume(const Cuboid& a, const Cuboid& b) {
  const double z_overlap = std::min(a.center_m.z() + 0.5 * a.size_m.z(), b.center_m.z() + 0.5 * b.size_m.z()) -
                           std::max(a.center_m.z() - 0.5 * a.size_m.z(), b.center_m.z() - 0.5 * b.size_m.z());
  if (z_overlap <= 0.0) return 0.0;
  // Footprints farther apart than their half diagonals cannot intersect.
  const double reach = 0.5 * (a.size_m.head<2>().norm() + b.size_m.head<2>().norm());
  if ((a.center_m.head<2>() - b.center_m.head<2>()).squaredNorm() >= reach * reach) return 0.0;
  return PolygonArea(ClipConvex(Footprint(a), Footprint(b))) * z_overlap;
}

const char* UncertaintyKindName(UncertaintyKind kind) {
  switch (kind) {
    case UncertaintyKind::kCertain:
      return "certain";
    case UncertaintyKind::kDetection:
      return "detection";
    case UncertaintyKind::kPosition:
      return "position";
  }
  return "unknown";
}

const char* SkipReasonName(SkipReason reason) {
  switch (reason) {
    case SkipReason::kNone:
      return "none";
    case SkipReason::kInvalidTrack:
      return "invalid_track";
    case SkipReason::kTooFewPoints:
      return "too_few_points";
    case SkipReason::kFilteredOut:
      return "filtered_out";
    case SkipReason::kNoPlane:
      return "no_plane";
    case SkipReason::kPlaneNotVertical:
      return "plane_not_vertical";
    case SkipReason::kTrackAlreadyCertain:
      return "track_already_certain";
    case SkipReason::kCoveredByCertain:
      return "covered_by_certain";
    case SkipReason::kFaceTooSmall:
      return "face_too_small";
    case SkipReason::kFaceTooLarge:
      return "face_too_large";
  }
  return "unknown";
}

const char* RemovalReasonName(RemovalReason reason) {
  switch (reason) {
    case RemovalReason::kBecameCertain:
      return "became_certain";
    case RemovalReason::kNearCertain:
      return "near_certain";
    case RemovalReason::kDiscardedClose:
      return "discarded_close";
    case RemovalReason::kJoinedOppositeFace:
      return "joined_opposite_face";
    case RemovalReason::kJoinedOverlapping:
      return "joined_overlapping";
    case RemovalReason::kJoinedTopSliver:
      return "joined_top_sliver";
  }
  return "unknown";
}

class MapCreator::Impl {
 public:
  explicit Impl(MapCreatorOptions options)
      : options_(std::move(options)), options_status_(ValidateMapCreatorOptions(options_)) {}

  absl::StatusOr<MapUpdate> Update(const FrameObservation& frame);
  // Forgets the (vehicle, track) pairs not reported for options_.track_key_retention_s of their vehicle's
  // frames, in the owner tables and in every object's tracks.
  void ForgetStaleTrackKeys();
  absl::Status Restore(std::vector<MapObject> objects, const NextMapIds& next_ids);

  const std::vector<MapObject>& objects() const { return objects_; }
  const MapObject* FindObject(int64_t id) const {
    const int index = IndexOf(id);
    return index < 0 ? nullptr : &objects_[index];
  }
  int64_t certain_count() const {
    return std::count_if(objects_.begin(), objects_.end(), [](const MapObject& o) { return o.certain(); });
  }
  const MapCreatorOptions& options() const { return options_; }

 private:
  // Per-call bookkeeping for the net MapUpdate.
  struct CallChanges {
    std::set<int64_t> created;
    std::set<int64_t> merged;
    std::map<int64_t, RemovalReason> removed;
    std::map<int64_t, int64_t> joined_into;  // kJoinedOppositeFace: folded id -> the id that holds it now
  };

  // Algorithm 1 lines 7-11 (steps 1-5): filters one track and lifts it into the world. Returns false and
  // fills the skip fields of `result` when the track is not usable. Reads the options only, so tracks can be
  // filtered concurrently, each thread with its own `scratch` (reused to spare allocations).
  bool Filter(const FrameObservation& frame, const TrackObservation& track, Detection* detection, TrackResult* result,
              std::vector<Eigen::Vector3f>* scratch) const;
  // Lines 12-19: the overlap test, merge or add, and the deletion of uncertain areas.
  void Integrate(const FrameObservation& frame, Detection detection, TrackResult* result, CallChanges* changes);
  void DeleteUncertainNear(const Cuboid& certain_cuboid, const TrackKey& key, CallChanges* changes);
  // The index of the certain object, other than the one at skip_index, that is the other face of the box
  // whose face is `face_points` (outward normal at yaw face_yaw_rad, boxed by `cuboid`) by the
  // merge_opposite_faces rule, or -1.
  int FindOppositeFace(const std::vector<Eigen::Vector3f>& face_points, double face_yaw_rad, const Cuboid& cuboid,
                       int skip_index) const;
  // merge_opposite_faces between map objects: when the certain object `id`, just merged into or added from a
  // detection of face yaw face_yaw_rad, is still one face and another certain object is the other face of
  // its box, the younger of the two is folded into the older. Returns the id of the object that holds the
  // detection afterwards.
  int64_t JoinOppositeFace(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint, CallChanges* changes);
  // join_overlapping_objects: when the certain object `id`, just merged into or added and refitted, overlaps
  // another certain object by join_overlap_threshold and the points of the two together fit in a box no larger
  // than max_face_size_m along any axis, the younger of the two is folded into the older (repeated
  // while one overlaps). Returns the id of the object that holds the detection afterwards.
  int64_t JoinOverlapping(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint, CallChanges* changes);
  // join_top_slivers: while the certain object `id` and another certain object are a top sliver and the box
  // it tops (either way round), folds them (Fold). Returns the id that holds the object now.
  int64_t JoinTopSlivers(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint, CallChanges* changes);
  // Whether the points of `sliver` are the top strip of a face of the box whose points are `box`'s.
  bool IsTopSliverOf(const MapObject& sliver, const MapObject& box) const;
  // The height part of that test, on the two objects' lowest and highest points (world z, metres).
  bool IsTopSliverHeight(double sliver_low_m, double sliver_high_m, double box_low_m, double box_high_m) const;
  // Folds the object at `index` and the one at `partner` into the older of the two (the smaller id), which is
  // refitted; the younger is removed for `reason`. Returns the kept id.
  int64_t Fold(int index, int partner, double face_yaw_rad, const Eigen::Vector3d& viewpoint, RemovalReason reason,
               CallChanges* changes);
  void DiscardCloseUncertain(const FrameObservation& frame, CallChanges* changes);
  void Remove(const std::vector<int64_t>& ids, RemovalReason reason, CallChanges* changes);
  // Refits the cuboid after a merge seen from `viewpoint` on a face of normal yaw face_yaw_rad.
  void Refit(MapObject* object, const Eigen::Vector3d& viewpoint, double face_yaw_rad) const;
  bool NearOrOverlapping(const Cuboid& a, const Cuboid& b) const {
    return (a.center_m - b.center_m).norm() <= options_.uncertain_delete_radius_m ||
           OverlapFraction(a, b) >= options_.overlap_threshold;
  }
  int IndexOf(int64_t id) const {
    for (size_t i = 0; i < objects_.size(); ++i) {
      if (objects_[i].id == id) return static_cast<int>(i);
    }
    return -1;
  }

  MapCreatorOptions options_;
  absl::Status options_status_;
  std::vector<MapObject> objects_;
  // The latest certain / uncertain object each (vehicle, track) went into.
  std::map<TrackKey, int64_t> certain_owner_;
  std::map<TrackKey, int64_t> uncertain_owner_;
  // When each remembered (vehicle, track) was last reported, and each vehicle's latest frame stamp, for
  // ForgetStaleTrackKeys; frames since it last ran.
  std::map<TrackKey, int64_t> track_last_seen_ns_;
  std::map<std::string, int64_t> vehicle_stamp_ns_;
  int frames_since_key_sweep_ = 0;
  int64_t next_certain_id_ = 1;
  int64_t next_uncertain_id_ = 1;                // magnitude of the next negative id
  std::vector<Eigen::Vector3f> scratch_points_;  // Filter()'s scratch on the calling thread
};

bool MapCreator::Impl::Filter(const FrameObservation& frame, const TrackObservation& track, Detection* detection,
                              TrackResult* result, std::vector<Eigen::Vector3f>* scratch) const {
  auto skip = [result](SkipReason reason, std::string detail) {
    result->skip_reason = reason;
    result->detail = std::move(detail);
    return false;
  };
  const bool box_finite = std::isfinite(track.x_min) && std::isfinite(track.x_max) && std::isfinite(track.y_min) &&
                          std::isfinite(track.y_max);
  if (track.track_id < 1) return skip(SkipReason::kInvalidTrack, absl::StrCat("track_id ", track.track_id, " < 1"));
  if (!std::isfinite(track.confidence) || track.confidence < 0.0f || track.confidence > 1.0f) {
    return skip(SkipReason::kInvalidTrack, absl::StrCat("confidence ", track.confidence, " outside [0, 1]"));
  }
  if (!box_finite || !(track.x_min < track.x_max) || !(track.y_min < track.y_max)) {
    return skip(SkipReason::kInvalidTrack, absl::StrCat("box (", track.x_min, ", ", track.y_min, ", ", track.x_max,
                                                        ", ", track.y_max, ") is not finite with min < max"));
  }

  // to_pointcloud_object: the finite points.
  std::vector<Eigen::Vector3f>& finite = *scratch;
  finite.clear();
  for (const Eigen::Vector3f& point : track.points_camera) {
    if (point.allFinite()) finite.push_back(point);
  }
  if (static_cast<int>(finite.size()) < options_.min_points) {
    return skip(SkipReason::kTooFewPoints, absl::StrCat(finite.size(), " finite of ", track.points_camera.size(),
                                                        " points, need ", options_.min_points));
  }

  // filter_pointcloud: SOR, passthrough, SAC plane.
  const std::vector<int> kept = StatisticalOutlierInliers(finite, options_.sor_mean_k, options_.sor_stddev_multiplier);
  CloudXYZ::Ptr inlying(new CloudXYZ);
  inlying->reserve(kept.size());
  for (const int index : kept)
    inlying->push_back(pcl::PointXYZ(finite[index].x(), finite[index].y(), finite[index].z()));

  CloudXYZ::Ptr near(new CloudXYZ);
  pcl::PassThrough<pcl::PointXYZ> passthrough;
  passthrough.setInputCloud(inlying);
  passthrough.setFilterFieldName("z");
  passthrough.setFilterLimits(static_cast<float>(options_.passthrough_min_depth_m),
                              static_cast<float>(options_.passthrough_max_depth_m));
  passthrough.filter(*near);
  if (static_cast<int>(near->size()) < options_.min_points) {
    return skip(SkipReason::kFilteredOut, absl::StrCat(inlying->size(), " points after SOR, ", near->size(),
                                                       " after passthrough, need ", options_.min_points));
  }

  // The face: the first vertical plane between min_face_size_m and max_face_size_m among up to
  // plane_fit_attempts planes, each fitted to the points the earlier ones left.
  std::vector<int> remaining(near->size());
  std::iota(remaining.begin(), remaining.end(), 0);
  FittedPlane face;
  // Points the face was fitted to (all but the inliers of rejected planes), less its support (see
  // inlier_fraction_ignores_support): the inlier fraction's denominator.
  size_t face_candidates = 0;
  SkipReason rejection = SkipReason::kNoPlane;
  std::string rejection_detail;
  bool found_face = false;
  const auto remove_inliers = [&remaining](const std::vector<int>& inliers) {
    std::vector<int> left;
    left.reserve(remaining.size());
    std::set_difference(remaining.begin(), remaining.end(), inliers.begin(), inliers.end(), std::back_inserter(left));
    remaining = std::move(left);
  };
  const auto is_vertical = [&](const FittedPlane& plane, double* tilt_deg) {
    const Eigen::Vector3d normal = frame.world_from_camera.linear() * plane.normal_camera;
    *tilt_deg = std::asin(std::min(1.0, std::abs(normal.z()))) / kDegToRad;
    return *tilt_deg <= options_.max_plane_tilt_deg;
  };
  for (int attempt = 0; attempt < options_.plane_fit_attempts; ++attempt) {
    FittedPlane plane;
    if (static_cast<int>(remaining.size()) < options_.min_points || !FitPlane(near, remaining, options_, &plane)) {
      if (attempt == 0) {
        rejection_detail = absl::StrCat("plane fit kept fewer than ", options_.min_points, " inliers of ",
                                        near->size(), " points");
      }
      break;
    }
    std::sort(plane.indices.begin(), plane.indices.end());
    double tilt_deg = 0.0;
    if (!is_vertical(plane, &tilt_deg)) {
      if (attempt == 0 || (rejection != SkipReason::kFaceTooSmall && rejection != SkipReason::kFaceTooLarge)) {
        rejection = SkipReason::kPlaneNotVertical;
        rejection_detail = absl::StrCat("plane normal is ", tilt_deg, " deg out of the floor plane, max ",
                                        options_.max_plane_tilt_deg);
      }
    } else if (const Eigen::Vector2d size = FaceSizeM(*near, plane, frame.world_from_camera);
               size.minCoeff() < options_.min_face_size_m) {
      rejection = SkipReason::kFaceTooSmall;
      rejection_detail = absl::StrCat("vertical plane of ", size.x(), " x ", size.y(), " m is smaller than ",
                                      options_.min_face_size_m, " m, too small for a box face");
    } else if (size.maxCoeff() > options_.max_face_size_m) {
      rejection = SkipReason::kFaceTooLarge;
      rejection_detail = absl::StrCat("vertical plane of ", size.x(), " x ", size.y(), " m is larger than ",
                                      options_.max_face_size_m, " m, too large for a box face");
    } else {
      face = std::move(plane);
      face_candidates = remaining.size();
      if (options_.inlier_fraction_ignores_support) {
        face_candidates -= CountBelowFace(*near, remaining, face.indices, frame.world_from_camera,
                                          options_.support_margin_m);
      }
      found_face = true;
      break;
    }
    result->inliers = std::max(result->inliers, static_cast<int>(plane.indices.size()));
    remove_inliers(plane.indices);
  }
  if (!found_face) return skip(rejection, rejection_detail);
  const Eigen::Vector3d normal_world = frame.world_from_camera.linear() * face.normal_camera;
  const int inlier_count = static_cast<int>(face.indices.size());
  result->inliers = inlier_count;

  Eigen::Vector3d centroid_camera = Eigen::Vector3d::Zero();
  for (const int index : face.indices) centroid_camera += near->points[index].getVector3fMap().cast<double>();
  centroid_camera /= inlier_count;

  // Uncertainty: detection (Td) and position (Tp).
  const PositionThresholds& tp = options_.position;
  uint32_t issues = 0;
  const double plane_distance_m = centroid_camera.norm();
  if (plane_distance_m > tp.max_plane_distance_m) issues |= kPlaneTooFar;
  const double inlier_fraction = static_cast<double>(inlier_count) / static_cast<double>(face_candidates);
  if (inlier_count < tp.min_inliers || inlier_fraction < tp.min_inlier_fraction) issues |= kTooFewInliers;
  const double cos_view =
      plane_distance_m > 0.0 ? std::abs(face.normal_camera.dot(centroid_camera) / plane_distance_m) : 0.0;
  const double view_angle_deg = std::acos(std::min(1.0, cos_view)) / kDegToRad;
  if (view_angle_deg > tp.max_view_angle_deg) issues |= kNotFrontal;
  if (tp.max_rising_behind_fraction < 1.0) {
    const RisingBehind rising =
        PointsRisingBehind(*near, remaining, face, centroid_camera, frame.world_from_camera, options_.support_margin_m,
                           options_.opposite_face_max_distance_m);
    if (rising.rise_m >= options_.min_face_size_m &&
        static_cast<double>(rising.points) > tp.max_rising_behind_fraction * static_cast<double>(inlier_count)) {
      issues |= kObjectBehind;
    }
  }
  result->face_candidates = static_cast<int>(face_candidates);
  result->plane_distance_m = plane_distance_m;
  result->view_angle_deg = view_angle_deg;
  if (track.x_min < tp.image_side_margin_px || track.x_max > frame.image_width - tp.image_side_margin_px) {
    issues |= kAtImageSide;
  }

  // to_world and compute_cuboid.
  detection->key = TrackKey{frame.vehicle_id, track.track_id};
  detection->confidence = track.confidence;
  detection->uncertain_in_detection = track.confidence < options_.detection_threshold;
  detection->position_issues = issues;
  detection->points_world.reserve(face.indices.size());
  const Eigen::Isometry3f world_from_camera = frame.world_from_camera.cast<float>();
  for (const int index : face.indices) {
    detection->points_world.push_back(world_from_camera * near->points[index].getVector3fMap());
  }
  detection->face_yaw_rad = std::atan2(normal_world.y(), normal_world.x());
  detection->cuboid = FitCuboid(detection->points_world, YawFromVotes(YawVote(detection->face_yaw_rad, 1.0)),
                                frame.world_from_camera.translation(), options_.min_object_size_m,
                                detection->face_yaw_rad, options_.min_object_depth_m);
  result->uncertain_in_detection = detection->uncertain_in_detection;
  result->position_issues = issues;
  return true;
}

void MapCreator::Impl::Refit(MapObject* object, const Eigen::Vector3d& viewpoint, double face_yaw_rad) const {
  object->cuboid = FitCuboid(object->points_world, YawFromVotes(object->yaw_votes), viewpoint,
                             options_.min_object_size_m, face_yaw_rad, options_.min_object_depth_m);
}

void MapCreator::Impl::Remove(const std::vector<int64_t>& ids, RemovalReason reason, CallChanges* changes) {
  if (ids.empty()) return;
  const std::set<int64_t> doomed(ids.begin(), ids.end());
  for (const int64_t id : ids) changes->removed.emplace(id, reason);
  for (auto* owners : {&certain_owner_, &uncertain_owner_}) {
    for (auto it = owners->begin(); it != owners->end();) {
      it = doomed.count(it->second) ? owners->erase(it) : std::next(it);
    }
  }
  objects_.erase(std::remove_if(objects_.begin(), objects_.end(),
                                [&doomed](const MapObject& object) { return doomed.count(object.id) > 0; }),
                 objects_.end());
}

void MapCreator::Impl::DeleteUncertainNear(const Cuboid& certain_cuboid, const TrackKey& key,
                                           CallChanges* changes) {
  std::vector<int64_t> became_certain;
  std::vector<int64_t> near_certain;
  for (const MapObject& object : objects_) {
    if (object.certain()) continue;
    if (std::binary_search(object.tracks.begin(), object.tracks.end(), key)) {
      became_certain.push_back(object.id);
    } else if (NearOrOverlapping(object.cuboid, certain_cuboid)) {
      near_certain.push_back(object.id);
    }
  }
  Remove(became_certain, RemovalReason::kBecameCertain, changes);
  Remove(near_certain, RemovalReason::kNearCertain, changes);
}

void MapCreator::Impl::Integrate(const FrameObservation& frame, Detection detection, TrackResult* result,
                                 CallChanges* changes) {
  const bool certain = detection.certain();
  if (!certain) {
    if (certain_owner_.count(detection.key)) {
      result->skip_reason = SkipReason::kTrackAlreadyCertain;
      result->detail = "an uncertain detection of a track that is already counted";
      return;
    }
    if (options_.suppress_uncertain_near_certain) {
      for (const MapObject& object : objects_) {
        if (object.certain() && NearOrOverlapping(object.cuboid, detection.cuboid)) {
          result->skip_reason = SkipReason::kCoveredByCertain;
          result->detail = absl::StrCat("an uncertain detection on counted object ", object.id);
          return;
        }
      }
    }
  }

  // overlap_test against every map object of the same certainty; the tracker's id lowers the bar.
  const std::map<TrackKey, int64_t>& owners = certain ? certain_owner_ : uncertain_owner_;
  const auto owner = owners.find(detection.key);
  const int64_t same_track_id = owner == owners.end() ? 0 : owner->second;
  int best_index = -1;
  double best_fraction = -1.0;
  for (size_t i = 0; i < objects_.size(); ++i) {
    const MapObject& object = objects_[i];
    if (object.certain() != certain) continue;
    const double fraction = OverlapFraction(object.cuboid, detection.cuboid);
    const double threshold =
        object.id == same_track_id ? options_.same_track_overlap_threshold : options_.overlap_threshold;
    if (fraction >= threshold && fraction > best_fraction) {
      best_fraction = fraction;
      best_index = static_cast<int>(i);
    }
  }

  if (best_index < 0 && certain && options_.merge_opposite_faces) {
    best_index = FindOppositeFace(detection.points_world, detection.face_yaw_rad, detection.cuboid, -1);
  }

  const Eigen::Vector3d viewpoint = frame.world_from_camera.translation();
  const double weight = static_cast<double>(detection.points_world.size());
  MapObject* target = nullptr;
  if (best_index >= 0) {
    // merge_to_map: concatenate, voxel grid, confidence = max, refit.
    target = &objects_[best_index];
    target->points_world.insert(target->points_world.end(), detection.points_world.begin(),
                                detection.points_world.end());
    target->points_world = Voxelize(target->points_world, options_.voxel_size_m);
    target->confidence = std::max(target->confidence, detection.confidence);
    target->first_stamp_ns = std::min(target->first_stamp_ns, frame.stamp_ns);
    target->last_stamp_ns = std::max(target->last_stamp_ns, frame.stamp_ns);
    result->decision = TrackDecision::kMerged;
    if (!changes->created.count(target->id)) changes->merged.insert(target->id);
  } else {
    // add_to_map.
    MapObject object;
    object.id = certain ? next_certain_id_++ : -(next_uncertain_id_++);
    object.confidence = detection.confidence;
    object.points_world = Voxelize(detection.points_world, options_.voxel_size_m);
    object.first_stamp_ns = frame.stamp_ns;
    object.last_stamp_ns = frame.stamp_ns;
    objects_.push_back(std::move(object));
    target = &objects_.back();
    result->decision = TrackDecision::kAdded;
    changes->created.insert(target->id);
  }
  target->observations += 1;
  if (detection.uncertain_in_detection) target->detection_uncertain_observations += 1;
  if (detection.position_issues != 0) target->position_uncertain_observations += 1;
  InsertSorted(detection.key.vehicle_id, &target->vehicle_ids);
  InsertSorted(detection.key, &target->tracks);
  target->yaw_votes += YawVote(detection.face_yaw_rad, weight);
  target->kind = certain                                             ? UncertaintyKind::kCertain
                 : target->confidence < options_.detection_threshold ? UncertaintyKind::kDetection
                                                                     : UncertaintyKind::kPosition;
  Refit(target, viewpoint, detection.face_yaw_rad);
  int64_t target_id = target->id;
  (certain ? certain_owner_ : uncertain_owner_)[detection.key] = target_id;
  if (certain && options_.merge_opposite_faces) {
    target_id = JoinOppositeFace(target_id, detection.face_yaw_rad, viewpoint, changes);
  }
  if (certain && options_.join_overlapping_objects) {
    target_id = JoinOverlapping(target_id, detection.face_yaw_rad, viewpoint, changes);
  }
  if (certain && options_.join_top_slivers) {
    target_id = JoinTopSlivers(target_id, detection.face_yaw_rad, viewpoint, changes);
  }
  result->object_id = target_id;

  if (certain) {
    // delete_uncertain_areas: the track's own uncertain past, and uncertain areas next to the counted box.
    // A copy of the cuboid alone, since Remove() may move objects_ around (the whole object, points and track
    // keys included, used to be copied at every certain integration; found in review).
    const Cuboid counted = objects_[IndexOf(target_id)].cuboid;
    DeleteUncertainNear(counted, detection.key, changes);
  }
}

int MapCreator::Impl::FindOppositeFace(const std::vector<Eigen::Vector3f>& face_points, double face_yaw_rad,
                                       const Cuboid& cuboid, int skip_index) const {
  if (face_points.empty()) return -1;
  const FaceAxes axes = FaceAxesInFrame(face_yaw_rad, cuboid.yaw_rad);
  const FrameExtent face = ExtentInFrame(face_points, cuboid.yaw_rad);
  // The face plane along the normal: its outermost point (the inliers spread by the plane tolerance).
  const double face_plane = axes.outward > 0.0 ? face.high[axes.normal] : face.low[axes.normal];
  const double search_radius_m = options_.opposite_face_max_distance_m + cuboid.size_m.head<2>().norm();
  int best_index = -1;
  double best_agreement = options_.opposite_face_min_iou;
  for (size_t i = 0; i < objects_.size(); ++i) {
    const MapObject& object = objects_[i];
    if (static_cast<int>(i) == skip_index || !object.certain() || object.points_world.empty()) continue;
    if ((object.cuboid.center_m.head<2>() - cuboid.center_m.head<2>()).norm() > search_radius_m) continue;
    const FrameExtent other = ExtentInFrame(object.points_world, cuboid.yaw_rad);
    if (other.high[axes.normal] - other.low[axes.normal] > options_.opposite_face_max_thickness_m) continue;
    // Depth of the other face's points behind this face (positive: behind), nearest and farthest.
    const double behind_near =
        axes.outward > 0.0 ? face_plane - other.high[axes.normal] : other.low[axes.normal] - face_plane;
    const double behind_far =
        axes.outward > 0.0 ? face_plane - other.low[axes.normal] : other.high[axes.normal] - face_plane;
    if (behind_near < options_.opposite_face_max_thickness_m || behind_far > options_.opposite_face_max_distance_m) {
      continue;
    }
    // A face seen in part across (through the gap beside its box) still reaches the box's top.
    const bool partial_view = options_.opposite_face_partial_views &&
                              std::abs(face.high.z() - other.high.z()) <= options_.opposite_face_top_tolerance_m;
    const double across = partial_view
                              ? IntervalOverlapOfShorter(face.low[axes.across], face.high[axes.across],
                                                         other.low[axes.across], other.high[axes.across])
                              : IntervalIou(face.low[axes.across], face.high[axes.across], other.low[axes.across],
                                            other.high[axes.across]);
    const double agreement = across * IntervalIou(face.low.z(), face.high.z(), other.low.z(), other.high.z());
    if (agreement >= best_agreement) {
      best_agreement = agreement;
      best_index = static_cast<int>(i);
    }
  }
  return best_index;
}

int64_t MapCreator::Impl::JoinOppositeFace(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint,
                                           CallChanges* changes) {
  const int index = IndexOf(id);
  const MapObject& grown = objects_[index];
  const FaceAxes axes = FaceAxesInFrame(face_yaw_rad, grown.cuboid.yaw_rad);
  const FrameExtent extent = ExtentInFrame(grown.points_world, grown.cuboid.yaw_rad);
  if (extent.high[axes.normal] - extent.low[axes.normal] > options_.opposite_face_max_thickness_m) return id;
  const int partner = FindOppositeFace(grown.points_world, face_yaw_rad, grown.cuboid, index);
  if (partner < 0) return id;
  return Fold(index, partner, face_yaw_rad, viewpoint, RemovalReason::kJoinedOppositeFace, changes);
}

int64_t MapCreator::Impl::JoinOverlapping(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint,
                                          CallChanges* changes) {
  while (true) {
    const int index = IndexOf(id);
    int partner = -1;
    double best_fraction = -1.0;
    const MapObject& grown = objects_[index];
    const FrameExtent grown_extent = ExtentInFrame(grown.points_world, grown.cuboid.yaw_rad);
    for (size_t i = 0; i < objects_.size(); ++i) {
      if (static_cast<int>(i) == index || !objects_[i].certain()) continue;
      const double fraction = OverlapFraction(grown.cuboid, objects_[i].cuboid);
      if (fraction < options_.join_overlap_threshold || fraction <= best_fraction) continue;
      // One box: the two objects' points together fit within max_face_size_m along every axis.
      const FrameExtent other = ExtentInFrame(objects_[i].points_world, grown.cuboid.yaw_rad);
      const Eigen::Vector3d joined_size =
          grown_extent.high.cwiseMax(other.high) - grown_extent.low.cwiseMin(other.low);
      if (joined_size.maxCoeff() <= options_.max_face_size_m) {
        best_fraction = fraction;
        partner = static_cast<int>(i);
      }
    }
    if (partner < 0) return id;
    id = Fold(index, partner, face_yaw_rad, viewpoint, RemovalReason::kJoinedOverlapping, changes);
  }
}

bool MapCreator::Impl::IsTopSliverOf(const MapObject& sliver, const MapObject& box) const {
  if (sliver.points_world.empty() || box.points_world.empty()) return false;
  const FrameExtent s = ExtentInFrame(sliver.points_world, box.cuboid.yaw_rad);
  const FrameExtent b = ExtentInFrame(box.points_world, box.cuboid.yaw_rad);
  if (!IsTopSliverHeight(s.low.z(), s.high.z(), b.low.z(), b.high.z())) return false;
  const Eigen::Vector3d sliver_size = s.high - s.low;
  const int normal = sliver_size.x() <= sliver_size.y() ? 0 : 1;
  const int across = 1 - normal;
  if (sliver_size[normal] > options_.opposite_face_max_thickness_m) return false;
  // The gap along the normal between the sliver's face and the box's points (0 when they overlap).
  const double gap = std::max({0.0, s.low[normal] - b.high[normal], b.low[normal] - s.high[normal]});
  if (gap > options_.opposite_face_max_distance_m) return false;
  const double covered = std::min(s.high[across], b.high[across]) - std::max(s.low[across], b.low[across]);
  if (covered < options_.sliver_min_across_overlap * sliver_size[across]) return false;
  const Eigen::Vector3d joined_size = s.high.cwiseMax(b.high) - s.low.cwiseMin(b.low);
  return joined_size.maxCoeff() <= options_.max_face_size_m;
}

bool MapCreator::Impl::IsTopSliverHeight(double sliver_low_m, double sliver_high_m, double box_low_m,
                                         double box_high_m) const {
  return std::abs(sliver_high_m - box_high_m) <= options_.sliver_top_tolerance_m &&
         sliver_high_m - sliver_low_m <= options_.sliver_max_height_fraction * (box_high_m - box_low_m);
}

int64_t MapCreator::Impl::JoinTopSlivers(int64_t id, double face_yaw_rad, const Eigen::Vector3d& viewpoint,
                                         CallChanges* changes) {
  const auto height_range = [](const MapObject& object) {
    Eigen::Vector2d range(std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity());
    for (const Eigen::Vector3f& point : object.points_world) {
      range = Eigen::Vector2d(std::min(range.x(), static_cast<double>(point.z())),
                              std::max(range.y(), static_cast<double>(point.z())));
    }
    return range;
  };
  while (true) {
    const int index = IndexOf(id);
    const MapObject& grown = objects_[index];
    const Eigen::Vector2d grown_height = height_range(grown);
    int partner = -1;
    for (size_t i = 0; i < objects_.size() && partner < 0; ++i) {
      const MapObject& other = objects_[i];
      if (static_cast<int>(i) == index || !other.certain()) continue;
      if ((other.cuboid.center_m.head<2>() - grown.cuboid.center_m.head<2>()).norm() >
          options_.opposite_face_max_distance_m + options_.max_face_size_m) {
        continue;
      }
      // The heights first: most neighbours fail them, and they need no frame.
      const Eigen::Vector2d other_height = height_range(other);
      if ((IsTopSliverHeight(grown_height.x(), grown_height.y(), other_height.x(), other_height.y()) &&
           IsTopSliverOf(grown, other)) ||
          (IsTopSliverHeight(other_height.x(), other_height.y(), grown_height.x(), grown_height.y()) &&
           IsTopSliverOf(other, grown))) {
        partner = static_cast<int>(i);
      }
    }
    if (partner < 0) return id;
    id = Fold(index, partner, face_yaw_rad, viewpoint, RemovalReason::kJoinedTopSliver, changes);
  }
}

int64_t MapCreator::Impl::Fold(int index, int partner, double face_yaw_rad, const Eigen::Vector3d& viewpoint,
                               RemovalReason reason, CallChanges* changes) {
  // The older object (the smaller id) keeps its id.
  const bool grown_is_older = objects_[index].id < objects_[partner].id;
  MapObject& kept = objects_[grown_is_older ? index : partner];
  const MapObject& folded = objects_[grown_is_older ? partner : index];
  kept.points_world.insert(kept.points_world.end(), folded.points_world.begin(), folded.points_world.end());
  kept.points_world = Voxelize(kept.points_world, options_.voxel_size_m);
  kept.confidence = std::max(kept.confidence, folded.confidence);
  kept.observations += folded.observations;
  kept.detection_uncertain_observations += folded.detection_uncertain_observations;
  kept.position_uncertain_observations += folded.position_uncertain_observations;
  kept.first_stamp_ns = std::min(kept.first_stamp_ns, folded.first_stamp_ns);
  kept.last_stamp_ns = std::max(kept.last_stamp_ns, folded.last_stamp_ns);
  for (const std::string& vehicle_id : folded.vehicle_ids) InsertSorted(vehicle_id, &kept.vehicle_ids);
  for (const TrackKey& key : folded.tracks) InsertSorted(key, &kept.tracks);
  kept.yaw_votes += folded.yaw_votes;
  Refit(&kept, viewpoint, face_yaw_rad);
  if (!changes->created.count(kept.id)) changes->merged.insert(kept.id);
  const int64_t kept_id = kept.id;
  const int64_t folded_id = folded.id;
  for (auto& [key, owner] : certain_owner_) {
    if (owner == folded_id) owner = kept_id;
  }
  Remove({folded_id}, reason, changes);
  changes->joined_into[folded_id] = kept_id;
  return kept_id;
}

void MapCreator::Impl::DiscardCloseUncertain(const FrameObservation& frame, CallChanges* changes) {
  if (options_.close_discard_distance_m <= 0.0) return;
  const Eigen::Vector2d vehicle_xy = frame.world_from_vehicle.translation().head<2>();
  const Rigid3 camera_from_world = frame.world_from_camera.inverse();
  const double cos_max_angle = std::cos(options_.close_discard_max_view_angle_deg * kDegToRad);
  std::vector<int64_t> discarded;
  for (const MapObject& object : objects_) {
    if (object.certain()) continue;
    if ((object.cuboid.center_m.head<2>() - vehicle_xy).norm() > options_.close_discard_distance_m) continue;
    const Eigen::Vector3d in_camera = camera_from_world * object.cuboid.center_m;
    const double range = in_camera.norm();
    if (range * range < kTinySquaredNorm || in_camera.z() <= 0.0) continue;
    if (in_camera.z() / range >= cos_max_angle) discarded.push_back(object.id);
  }
  Remove(discarded, RemovalReason::kDiscardedClose, changes);
}

absl::StatusOr<MapUpdate> MapCreator::Impl::Update(const FrameObservation& frame) {
  if (!options_status_.ok()) return options_status_;
  if (frame.vehicle_id.empty()) return absl::InvalidArgumentError("FrameObservation.vehicle_id is empty");
  if (frame.image_width <= 0 || frame.image_height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("FrameObservation image size ", frame.image_width, "x", frame.image_height, " must be positive"));
  }
  if (!IsRigid(frame.world_from_camera)) {
    return absl::InvalidArgumentError("FrameObservation.world_from_camera is not a finite rigid transform");
  }
  if (!IsRigid(frame.world_from_vehicle)) {
    return absl::InvalidArgumentError("FrameObservation.world_from_vehicle is not a finite rigid transform");
  }

  MapUpdate update;
  CallChanges changes;
  update.tracks.reserve(frame.tracks.size());
  // Steps 1-5 for every track on filter_threads threads, then steps 6-9 in input order, so the result does not
  // depend on the number of threads. Each thread takes the next track not yet taken, the tracks with the most
  // points first, so that one large crop does not leave the other threads idle at the frame's end.
  const size_t track_count = frame.tracks.size();
  std::vector<Detection> detections(track_count);
  std::vector<TrackResult> results(track_count);
  std::vector<char> filtered(track_count, 0);
  std::vector<size_t> largest_first(track_count);
  std::iota(largest_first.begin(), largest_first.end(), size_t{0});
  std::stable_sort(largest_first.begin(), largest_first.end(), [&frame](size_t a, size_t b) {
    return frame.tracks[a].points_camera.size() > frame.tracks[b].points_camera.size();
  });
  std::atomic<size_t> next_untaken{0};
  const auto filter_untaken = [&](std::vector<Eigen::Vector3f>* scratch) {
    for (size_t taken = next_untaken++; taken < track_count; taken = next_untaken++) {
      const size_t t = largest_first[taken];
      results[t].track_id = frame.tracks[t].track_id;
      filtered[t] = Filter(frame, frame.tracks[t], &detections[t], &results[t], scratch) ? 1 : 0;
    }
  };
  const size_t threads = std::max<size_t>(1, std::min<size_t>(options_.filter_threads, track_count));
  std::vector<std::thread> helpers;
  std::vector<std::vector<Eigen::Vector3f>> helper_scratch(threads - 1);
  for (size_t thread = 1; thread < threads; ++thread) {
    try {
      helpers.emplace_back(filter_untaken, &helper_scratch[thread - 1]);
    } catch (const std::system_error&) {
      break;  // the system refused a thread: the threads started, this one among them, take all tracks
    }
  }
  filter_untaken(&scratch_points_);
  for (std::thread& helper : helpers) helper.join();
  for (size_t t = 0; t < track_count; ++t) {
    TrackResult& result = results[t];
    if (filtered[t]) Integrate(frame, std::move(detections[t]), &result, &changes);
    if (result.skip_reason != SkipReason::kNone) result.decision = TrackDecision::kSkipped;
    update.tracks.push_back(std::move(result));
  }
  DiscardCloseUncertain(frame, &changes);
  // A track merged earlier in the frame into an object that a later track's join folded away now names the
  // object that holds it.
  for (TrackResult& result : update.tracks) {
    for (auto it = changes.joined_into.find(result.object_id); it != changes.joined_into.end();
         it = changes.joined_into.find(result.object_id)) {
      result.object_id = it->second;
    }
  }

  for (const int64_t id : changes.created) {
    if (!changes.removed.count(id)) update.added_ids.push_back(id);
  }
  for (const int64_t id : changes.merged) {
    if (!changes.removed.count(id)) update.updated_ids.push_back(id);
  }
  for (const auto& [id, reason] : changes.removed) {
    if (!changes.created.count(id)) update.removed.push_back(RemovedObject{id, reason});
  }
  vehicle_stamp_ns_[frame.vehicle_id] = frame.stamp_ns;
  for (const TrackObservation& track : frame.tracks) {
    track_last_seen_ns_[TrackKey{frame.vehicle_id, track.track_id}] = frame.stamp_ns;
  }
  if (++frames_since_key_sweep_ >= kFramesPerTrackKeySweep) {
    ForgetStaleTrackKeys();
    frames_since_key_sweep_ = 0;
  }
  return update;
}

void MapCreator::Impl::ForgetStaleTrackKeys() {
  const auto retention_ns = static_cast<int64_t>(options_.track_key_retention_s * 1e9);
  std::vector<TrackKey> stale;  // ascending, as the map iterates
  for (auto it = track_last_seen_ns_.begin(); it != track_last_seen_ns_.end();) {
    const int64_t latest_ns = vehicle_stamp_ns_[it->first.vehicle_id];
    // Also a pair seen "after" its vehicle's latest frame: the vehicle's clock started again.
    if (it->second < latest_ns - retention_ns || it->second > latest_ns) {
      certain_owner_.erase(it->first);
      uncertain_owner_.erase(it->first);
      stale.push_back(it->first);
      it = track_last_seen_ns_.erase(it);
    } else {
      ++it;
    }
  }
  if (stale.empty()) return;
  for (MapObject& object : objects_) {
    object.tracks.erase(std::remove_if(object.tracks.begin(), object.tracks.end(),
                                       [&stale](const TrackKey& key) {
                                         return std::binary_search(stale.begin(), stale.end(), key);
                                       }),
                        object.tracks.end());
  }
}

absl::Status MapCreator::Impl::Restore(std::vector<MapObject> objects, const NextMapIds& next_ids) {
  if (next_ids.certain < 1 || next_ids.uncertain < 1) {
    return absl::InvalidArgumentError(absl::StrCat("next map ids must be at least 1; got ", next_ids.certain,
                                                   " (certain) and ", next_ids.uncertain, " (uncertain)"));
  }
  std::set<int64_t> ids;
  int64_t max_certain = 0;
  int64_t max_uncertain = 0;
  for (const MapObject& object : objects) {
    if (object.id == 0) return absl::InvalidArgumentError("MapObject.id 0 is not a valid map id");
    if (!ids.insert(object.id).second) {
      return absl::InvalidArgumentError(absl::StrCat("MapObject.id ", object.id, " appears twice"));
    }
    if (object.certain() != (object.kind == UncertaintyKind::kCertain)) {
      return absl::InvalidArgumentError(absl::StrCat("MapObject ", object.id, " has kind ",
                                                     UncertaintyKindName(object.kind),
                                                     ": positive ids are certain, negative ids uncertain"));
    }
    const bool finite = object.cuboid.center_m.allFinite() && object.cuboid.size_m.allFinite() &&
                        std::isfinite(object.cuboid.yaw_rad) && object.yaw_votes.allFinite() &&
                        std::all_of(object.points_world.begin(), object.points_world.end(),
                                    [](const Eigen::Vector3f& p) { return p.allFinite(); });
    if (!finite || (object.cuboid.size_m.array() < 0.0).any()) {
      return absl::InvalidArgumentError(absl::StrCat("MapObject ", object.id, " has non-finite geometry"));
    }
    max_certain = std::max(max_certain, object.id);
    max_uncertain = std::max(max_uncertain, -object.id);
  }
  objects_ = std::move(objects);
  certain_owner_.clear();
  uncertain_owner_.clear();
  track_last_seen_ns_.clear();
  vehicle_stamp_ns_.clear();
  frames_since_key_sweep_ = 0;
  for (MapObject& object : objects_) {
    std::sort(object.vehicle_ids.begin(), object.vehicle_ids.end());
    object.vehicle_ids.erase(std::unique(object.vehicle_ids.begin(), object.vehicle_ids.end()),
                             object.vehicle_ids.end());
    std::sort(object.tracks.begin(), object.tracks.end());
    object.tracks.erase(std::unique(object.tracks.begin(), object.tracks.end()), object.tracks.end());
    if (object.yaw_votes.squaredNorm() < kTinySquaredNorm) {
      object.yaw_votes = YawVote(object.cuboid.yaw_rad, std::max<double>(1.0, object.points_world.size()));
    }
    for (const TrackKey& key : object.tracks) {
      (object.certain() ? certain_owner_ : uncertain_owner_)[key] = object.id;
      int64_t& last_seen_ns = track_last_seen_ns_[key];
      last_seen_ns = std::max(last_seen_ns, object.last_stamp_ns);
      int64_t& vehicle_ns = vehicle_stamp_ns_[key.vehicle_id];
      vehicle_ns = std::max(vehicle_ns, object.last_stamp_ns);
    }
  }
  next_certain_id_ = std::max(max_certain + 1, next_ids.certain);
  next_uncertain_id_ = std::max(max_uncertain + 1, next_ids.uncertain);
  return absl::OkStatus();
}

MapCreator::MapCreator(MapCreatorOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  // A failed plane fit on a degenerate sample is an ordinary outcome here (the track is skipped with a
  // reason); PCL would print a warning per sample to stderr.
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
}
MapCreator::~MapCreator() = default;
MapCreator::MapCreator(MapCreator&&) noexcept = default;
MapCreator& MapCreator::operator=(MapCreator&&) noexcept = default;

absl::StatusOr<std::unique_ptr<MapCreator>> MapCreator::Create(MapCreatorOptions options) {
  if (absl::Status status = ValidateMapCreatorOptions(options); !status.ok()) return status;
  return std::make_unique<MapCreator>(std::move(options));
}

absl::StatusOr<MapUpdate> MapCreator::Update(const FrameObservation& frame) { return impl_->Update(frame); }
absl::Status MapCreator::Restore(std::vector<MapObject> objects, const NextMapIds& next_ids) {
  return impl_->Restore(std::move(objects), next_ids);
}
const std::vector<MapObject>& MapCreator::objects() const { return impl_->objects(); }
const MapObject* MapCreator::FindObject(int64_t id) const { return impl_->FindObject(id); }
int64_t MapCreator::certain_count() const { return impl_->certain_count(); }
int64_t MapCreator::uncertain_count() const {
  return static_cast<int64_t>(impl_->objects().size()) - impl_->certain_count();
}
const MapCreatorOptions& MapCreator::options() const { return impl_->options(); }

}  // namespace rackscan::mapping
