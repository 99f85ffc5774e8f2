#include "services/navigation/explore/training_env.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

// Seeds of the generator and of the start pose are decorrelated by these odd constants.
constexpr uint64_t kWarehouseSeedSalt = 0x9E3779B97F4A7C15ull;
constexpr uint64_t kStartSeedSalt = 0xC2B2AE3D27D4EB4Full;
// Uniform draws of the start pose before giving up.
constexpr int kMaxStartAttempts = 10000;
// Collision checks per control step along the travelled arc.
constexpr int kCollisionSubsteps = 4;
// Clutter boxes stand against a wall, this far from it at most (metres).
constexpr double kObstacleWallGapM = 0.1;
// Attempts to place one clutter box without overlapping a rack.
constexpr int kMaxObstacleAttempts = 50;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(std::mt19937_64& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }

absl::Status CheckRange(const char* name, double lo, double hi, bool positive) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi || (positive && lo <= 0.0) || lo < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("warehouse option ", name, ": need ", positive ? "0 < " : "0 <= ",
                                                   "min <= max, got [", lo, ", ", hi, "]"));
  }
  return absl::OkStatus();
}

// Marks every cell whose centre lies in the axis-aligned box [x0, x1] x [y0, y1] (world metres).
void FillBox(Warehouse2d& w, double x0, double y0, double x1, double y1) {
  for (int iy = 0; iy < w.height_cells; ++iy) {
    const double y = w.origin.y() + (iy + 0.5) * w.cell_size_m;
    if (y < y0 || y > y1) continue;
    for (int ix = 0; ix < w.width_cells; ++ix) {
      const double x = w.origin.x() + (ix + 0.5) * w.cell_size_m;
      if (x >= x0 && x <= x1) w.occupied[static_cast<size_t>(iy) * w.width_cells + ix] = 1;
    }
  }
}

}  // namespace

bool Warehouse2d::CellOf(const Eigen::Vector2d& world, int* ix, int* iy) const {
  const double fx = (world.x() - origin.x()) / cell_size_m;
  const double fy = (world.y() - origin.y()) / cell_size_m;
  if (!(fx >= 0 && fy >= 0 && fx < width_cells && fy < height_cells)) return false;
  *ix = static_cast<int>(fx);
  *iy = static_cast<int>(fy);
  return true;
}

bool Warehouse2d::IsOccupied(const Eigen::Vector2d& world) const {
  int ix = 0;
  int iy = 0;
  if (!CellOf(world, &ix, &iy)) return true;
  return occupied[static_cast<size_t>(iy) * width_cells + ix] != 0;
}

double Warehouse2d::ClearanceAt(const Eigen::Vector2d& world) const {
  int ix = 0;
  int iy = 0;
  if (!CellOf(world, &ix, &iy)) return 0.0;
  return clearance_m[static_cast<size_t>(iy) * width_cells + ix];
}

bool Warehouse2d::LineOfSight(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const double step_m = 0.5 * cell_size_m;
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_m)));
  for (int k = 0; k <= steps; ++k) {
    if (IsOccupied(a + (b - a) * (static_cast<double>(k) / steps))) return false;
  }
  return true;
}

absl::StatusOr<Warehouse2d> GenerateWarehouse2d(uint64_t seed, const WarehouseGenOptions& o) {
  if (!std::isfinite(o.cell_size_m) || o.cell_size_m <= 0.0 || !std::isfinite(o.bay_width_m) ||
      o.bay_width_m <= 0.0 || !std::isfinite(o.face_segment_m) || o.face_segment_m <= 0.0 ||
      !std::isfinite(o.wall_thickness_m) || o.wall_thickness_m <= 0.0) {
    return absl::InvalidArgumentError("warehouse options: cell size, bay width, face segment and wall thickness "
                                      "must be finite and > 0");
  }
  if (o.min_rack_rows < 1 || o.min_rack_rows > o.max_rack_rows || o.min_bays_per_row < 1 ||
      o.min_bays_per_row > o.max_bays_per_row || o.min_obstacles < 0 || o.min_obstacles > o.max_obstacles ||
      o.min_uncertain_areas < 0 || o.min_uncertain_areas > o.max_uncertain_areas) {
    return absl::InvalidArgumentError("warehouse options: counts need 1 <= min <= max (0 <= min for obstacles "
                                      "and uncertain areas)");
  }
  for (absl::Status s : {CheckRange("rack_depth_m", o.min_rack_depth_m, o.max_rack_depth_m, true),
                         CheckRange("aisle_width_m", o.min_aisle_width_m, o.max_aisle_width_m, true),
                         CheckRange("cross_aisle_m", o.min_cross_aisle_m, o.max_cross_aisle_m, true),
                         CheckRange("side_lane_m", o.min_side_lane_m, o.max_side_lane_m, true),
                         CheckRange("obstacle_size_m", o.min_obstacle_size_m, o.max_obstacle_size_m, true)}) {
    if (!s.ok()) return s;
  }
  std::mt19937_64 rng(seed ^ kWarehouseSeedSalt);
  Warehouse2d w;
  w.seed = seed;
  w.cell_size_m = o.cell_size_m;
  const int rows = UniformInt(rng, o.min_rack_rows, o.max_rack_rows);
  const int bays = UniformInt(rng, o.min_bays_per_row, o.max_bays_per_row);
  const double depth = Uniform(rng, o.min_rack_depth_m, o.max_rack_depth_m);
  const double aisle = Uniform(rng, o.min_aisle_width_m, o.max_aisle_width_m);
  const double cross = Uniform(rng, o.min_cross_aisle_m, o.max_cross_aisle_m);
  const double side = Uniform(rng, o.min_side_lane_m, o.max_side_lane_m);
  const double rack_length = bays * o.bay_width_m;
  const double hall_x = 2 * cross + rack_length;
  const double hall_y = 2 * side + rows * depth + (rows - 1) * aisle;
  w.rack_rows = rows;
  w.origin = Eigen::Vector2d(-o.wall_thickness_m, -o.wall_thickness_m);
  w.width_cells = static_cast<int>(std::ceil((hall_x + 2 * o.wall_thickness_m) / o.cell_size_m));
  w.height_cells = static_cast<int>(std::ceil((hall_y + 2 * o.wall_thickness_m) / o.cell_size_m));
  w.occupied.assign(static_cast<size_t>(w.width_cells) * w.height_cells, 0);
  // Walls: everything outside the hall interior [0, hall_x] x [0, hall_y].
  for (int iy = 0; iy < w.height_cells; ++iy) {
    const double y = w.origin.y() + (iy + 0.5) * w.cell_size_m;
    for (int ix = 0; ix < w.width_cells; ++ix) {
      const double x = w.origin.x() + (ix + 0.5) * w.cell_size_m;
      if (x < 0 || y < 0 || x > hall_x || y > hall_y) w.occupied[static_cast<size_t>(iy) * w.width_cells + ix] = 1;
    }
  }
  // Racks and their two long faces.
  const int segments_per_face = std::max(1, static_cast<int>(std::floor(rack_length / o.face_segment_m)));
  for (int r = 0; r < rows; ++r) {
    const double y0 = side + r * (depth + aisle);
    const double y1 = y0 + depth;
    FillBox(w, cross, y0, cross + rack_length, y1);
    for (int k = 0; k < segments_per_face; ++k) {
      const double x = cross + (k + 0.5) * rack_length / segments_per_face;
      w.faces.push_back({Eigen::Vector2d(x, y0), Eigen::Vector2d(0, -1)});
      w.faces.push_back({Eigen::Vector2d(x, y1), Eigen::Vector2d(0, 1)});
    }
  }
  // Clutter against the end walls (cross aisles) and side walls, so no passage is closed.
  const int obstacles = UniformInt(rng, o.min_obstacles, o.max_obstacles);
  for (int i = 0; i < obstacles; ++i) {
    const double sx = Uniform(rng, o.min_obstacle_size_m, o.max_obstacle_size_m);
    const double sy = Uniform(rng, o.min_obstacle_size_m, o.max_obstacle_size_m);
    for (int attempt = 0; attempt < kMaxObstacleAttempts; ++attempt) {
      const int wall = UniformInt(rng, 0, 3);  // 0: x = 0, 1: x = hall_x, 2: y = 0, 3: y = hall_y
      double x0 = 0;
      double y0 = 0;
      if (wall < 2) {
        x0 = wall == 0 ? kObstacleWallGapM : hall_x - kObstacleWallGapM - sx;
        y0 = Uniform(rng, 0.0, hall_y - sy);
      } else {
        x0 = Uniform(rng, 0.0, hall_x - sx);
        y0 = wall == 2 ? kObstacleWallGapM : hall_y - kObstacleWallGapM - sy;
        // Keep the side lanes open in front of the rack faces: only beside the racks' ends.
        if (x0 + sx > cross && x0 < cross + rack_length) continue;
      }
      FillBox(w, x0, y0, x0 + sx, y0 + sy);
      break;
    }
  }
  // Uncertain areas in front of random face segments, at most one per segment.
  const int areas = std::min<int>(UniformInt(rng, o.min_uncertain_areas, o.max_uncertain_areas),
                                  static_cast<int>(w.faces.size()));
  std::vector<int> order(w.faces.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  for (int i = 0; i < areas; ++i) {
    const FaceSegment& face = w.faces[static_cast<size_t>(order[static_cast<size_t>(i)])];
    w.uncertain_areas.push_back({face.point + face.normal * o.uncertain_area_offset_m, o.uncertain_area_radius_m});
  }
  // Clearance: Euclidean distance transform of the free cells.
  cv::Mat free_mask(w.height_cells, w.width_cells, CV_8UC1);
  for (int iy = 0; iy < w.height_cells; ++iy) {
    for (int ix = 0; ix < w.width_cells; ++ix) {
      free_mask.at<uint8_t>(iy, ix) = w.occupied[static_cast<size_t>(iy) * w.width_cells + ix] ? 0 : 255;
    }
  }
  cv::Mat distance_px;
  cv::distanceTransform(free_mask, distance_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  w.clearance_m.resize(w.occupied.size());
  for (int iy = 0; iy < w.height_cells; ++iy) {
    for (int ix = 0; ix < w.width_cells; ++ix) {
      w.clearance_m[static_cast<size_t>(iy) * w.width_cells + ix] =
          distance_px.at<float>(iy, ix) * static_cast<float>(w.cell_size_m);
    }
  }
  return w;
}

absl::StatusOr<TrainingEnv> TrainingEnv::Create(const TrainingEnvOptions& options) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(options.kinematics);
  if (!model.ok()) return model.status();
  if (!std::isfinite(options.control_step_s) || options.control_step_s <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("control_step_s must be > 0, got ", options.control_step_s));
  }
  if (options.max_episode_steps < 1 || options.trajectory_length < 1) {
    return absl::InvalidArgumentError("max_episode_steps and trajectory_length must be >= 1");
  }
  if (!IsValidFootprint(options.footprint) || !(options.camera_range_m > 0.0) || !(options.camera_fov_rad > 0.0) ||
      !(options.reach_radius_m > 0.0) || !(options.near_miss_margin_m >= 0.0)) {
    return absl::InvalidArgumentError("footprint radius, camera range/FOV and reach radius must be > 0, the near "
                                      "miss margin >= 0 and footprint front_x_m >= rear_x_m");
  }
  if (options.ego.size_px < 2 || !(options.ego.metres_per_pixel > 0.0)) {
    return absl::InvalidArgumentError("ego image needs size_px >= 2 and metres_per_pixel > 0");
  }
  // ObserveObstacleBounds samples half a pixel apart; at 45 degrees that lattice leaves gaps sqrt(2) x as wide.
  const double bounds_metres_per_pixel = ObstacleBoundsImageOptions(options.ego).metres_per_pixel;
  if (!(options.warehouse.cell_size_m > std::sqrt(0.5) * bounds_metres_per_pixel)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "warehouse cell_size_m (", options.warehouse.cell_size_m, ") must exceed 0.71 x the obstacle bounds image's ",
        bounds_metres_per_pixel, " m per pixel (the ego image's ", options.ego.metres_per_pixel, " / ",
        kObstacleBoundsUpsampling, "), or the image the shield checks can miss obstacle cells"));
  }
  return TrainingEnv(options, *model);
}

double TrainingEnv::FootprintMargin(const Pose2& pose) const {
  // The clearance is measured between cell centres: half a cell is the obstacle cell's own extent.
  return navigation::FootprintMargin(options_.footprint, pose, [this](const Eigen::Vector2d& point) {
    return warehouse_.ClearanceAt(point) - 0.5 * warehouse_.cell_size_m;
  });
}

bool TrainingEnv::InCollision(const Pose2& pose) const { return FootprintMargin(pose) < 0.0; }

absl::Status TrainingEnv::Reset(uint64_t warehouse_seed) {
  absl::StatusOr<Warehouse2d> warehouse = GenerateWarehouse2d(warehouse_seed, options_.warehouse);
  if (!warehouse.ok()) return warehouse.status();
  warehouse_ = *std::move(warehouse);
  std::mt19937_64 rng(warehouse_seed ^ kStartSeedSalt);
  const double x_max = warehouse_.origin.x() + warehouse_.width_cells * warehouse_.cell_size_m;
  const double y_max = warehouse_.origin.y() + warehouse_.height_cells * warehouse_.cell_size_m;
  bool placed = false;
  for (int attempt = 0; attempt < kMaxStartAttempts && !placed; ++attempt) {
    Pose2 pose{Uniform(rng, warehouse_.origin.x(), x_max), Uniform(rng, warehouse_.origin.y(), y_max),
               Uniform(rng, -M_PI, M_PI)};
    if (FootprintMargin(pose) >= options_.start_clearance_m - options_.footprint.radius_m) {
      pose_ = pose;
      placed = true;
    }
  }
  if (!placed) {
    return absl::FailedPreconditionError(
        absl::StrCat("warehouse ", warehouse_seed, " has no start pose with clearance ", options_.start_clearance_m));
  }
  seen_.assign(warehouse_.faces.size(), 0);
  resolved_flags_.assign(warehouse_.uncertain_areas.size(), 0);
  trajectory_.clear();
  trajectory_.push_back(Eigen::Vector2d(pose_.x_m, pose_.y_m));
  speed_mps_ = 0.0;
  steps_ = 0;
  faces_seen_ = 0;
  resolved_ = 0;
  collisions_ = 0;
  episode_reward_ = 0.0;
  running_ = true;
  // What is in view at the start counts as seen but earns nothing.
  UpdateSeenFaces();
  UpdateResolvedAreas();
  return absl::OkStatus();
}

int TrainingEnv::UpdateSeenFaces() {
  const Eigen::Vector2d camera = pose_.Apply(Eigen::Vector2d(options_.camera_x_m, 0.0));
  const Eigen::Vector2d heading(std::cos(pose_.yaw_rad), std::sin(pose_.yaw_rad));
  const double cos_half_fov = std::cos(0.5 * options_.camera_fov_rad);
  const double range_sq = options_.camera_range_m * options_.camera_range_m;
  const double front_offset_m = 0.5 * warehouse_.cell_size_m;
  int fresh = 0;
  for (size_t i = 0; i < warehouse_.faces.size(); ++i) {
    if (seen_[i]) continue;
    const FaceSegment& face = warehouse_.faces[i];
    const Eigen::Vector2d target = face.point + face.normal * front_offset_m;
    const Eigen::Vector2d d = target - camera;
    const double dist_sq = d.squaredNorm();
    if (dist_sq > range_sq || dist_sq < 1e-9) continue;
    const double dist = std::sqrt(dist_sq);
    if (heading.dot(d) < cos_half_fov * dist) continue;
    if (-face.normal.dot(d) < options_.camera_min_incidence_cos * dist) continue;
    if (!warehouse_.LineOfSight(camera, target)) continue;
    seen_[i] = 1;
    ++fresh;
  }
  faces_seen_ += fresh;
  return fresh;
}

int TrainingEnv::UpdateResolvedAreas() {
  const Eigen::Vector2d position(pose_.x_m, pose_.y_m);
  int fresh = 0;
  for (size_t i = 0; i < warehouse_.uncertain_areas.size(); ++i) {
    if (resolved_flags_[i]) continue;
    if ((warehouse_.uncertain_areas[i].center - position).norm() <= options_.reach_radius_m) {
      resolved_flags_[i] = 1;
      ++fresh;
    }
  }
  resolved_ += fresh;
  return fresh;
}

absl::StatusOr<StepResult> TrainingEnv::Step(int action_index) {
  if (!running_) return absl::FailedPreconditionError("Step() without a running episode: call Reset() first");
  absl::StatusOr<kinematics::DriveCommand> command = kinematics::CommandForAction(action_index);
  if (!command.ok()) return command.status();
  StepResult result;
  result.reward = options_.reward_per_step;
  Pose2 next = pose_;
  for (int k = 1; k <= kCollisionSubsteps; ++k) {
    next = model_.IntegrateUnchecked(pose_, *command, options_.control_step_s * k / kCollisionSubsteps);
    if (InCollision(next)) {
      result.collision = true;
      break;
    }
  }
  pose_ = next;
  speed_mps_ = command->speed_mps;
  ++steps_;
  if (result.collision) {
    ++collisions_;
    result.reward += options_.reward_collision;
    result.done = true;
  } else {
    trajectory_.push_back(Eigen::Vector2d(pose_.x_m, pose_.y_m));
    while (static_cast<int>(trajectory_.size()) > options_.trajectory_length) trajectory_.pop_front();
    result.new_faces = UpdateSeenFaces();
    result.resolved = UpdateResolvedAreas();
    result.reward += options_.reward_per_face_segment * result.new_faces +
                     options_.reward_uncertain_area * result.resolved;
    if (FootprintMargin(pose_) < options_.near_miss_margin_m) {
      result.near_miss = true;
      result.reward += options_.reward_near_miss;
    }
    result.done = steps_ >= options_.max_episode_steps || faces_seen_ == static_cast<int>(seen_.size());
  }
  episode_reward_ += result.reward;
  if (result.done) running_ = false;
  return result;
}

double TrainingEnv::coverage() const {
  if (seen_.empty()) return 0.0;
  return static_cast<double>(faces_seen_) / static_cast<double>(seen_.size());
}

EgoImage TrainingEnv::Observe() const {
  EgoImage image(options_.ego, pose_);
  const int size = options_.ego.size_px;
  const double mpp = options_.ego.metres_per_pixel;
  const double half = size / 2.0;
  const double c = std::cos(pose_.yaw_rad);
  const double s = std::sin(pose_.yaw_rad);
  for (int row = 0; row < size; ++row) {
    const double vx = (half - (row + 0.5)) * mpp;
    for (int column = 0; column < size; ++column) {
      // The pixel centre in the world, as EgoImage::PixelToWorld, without a sin/cos per pixel.
      const double vy = (half - (column + 0.5)) * mpp;
      const Eigen::Vector2d world(pose_.x_m + c * vx - s * vy, pose_.y_m + s * vx + c * vy);
      if (warehouse_.IsOccupied(world)) image.Set(EgoImage::kObstacles, row, column);
      for (size_t i = 0; i < warehouse_.uncertain_areas.size(); ++i) {
        if (resolved_flags_[i]) continue;
        const UncertainArea& area = warehouse_.uncertain_areas[i];
        if ((world - area.center).squaredNorm() <= area.radius_m * area.radius_m) {
          image.Set(EgoImage::kExploreAreas, row, column);
        }
      }
    }
  }
  image.DrawWorldPolyline(EgoImage::kTrajectory, std::vector<Eigen::Vector2d>(trajectory_.begin(), trajectory_.end()));
  return image;
}

EgoImageOptions ObstacleBoundsImageOptions(const EgoImageOptions& ego) {
  EgoImageOptions bounds = ego;
  bounds.size_px = ego.size_px * kObstacleBoundsUpsampling;
  bounds.metres_per_pixel = ego.metres_per_pixel / kObstacleBoundsUpsampling;
  return bounds;
}

EgoImage TrainingEnv::ObserveObstacleBounds() const {
  const EgoImageOptions options = ObstacleBoundsImageOptions(options_.ego);
  EgoImage image(options, pose_);
  const int size = options.size_px;
  const double mpp = options.metres_per_pixel;
  const double half = size / 2.0;
  const double c = std::cos(pose_.yaw_rad);
  const double s = std::sin(pose_.yaw_rad);
  const double sample_spacing_m = 0.5 * mpp;
  for (int row = 0; row < size; ++row) {
    const double vx = (half - (row + 0.5)) * mpp;
    for (int column = 0; column < size; ++column) {
      const double vy = (half - (column + 0.5)) * mpp;
      bool touched = false;
      for (int i = -1; i <= 1 && !touched; ++i) {
        for (int j = -1; j <= 1 && !touched; ++j) {
          const double px = vx + i * sample_spacing_m;
          const double py = vy + j * sample_spacing_m;
          touched = warehouse_.IsOccupied(Eigen::Vector2d(pose_.x_m + c * px - s * py, pose_.y_m + s * px + c * py));
        }
      }
      if (touched) image.Set(EgoImage::kObstacles, row, column);
    }
  }
  return image;
}

void TrainingEnv::ObserveInto(float* out) const {
  const EgoImage image = Observe();
  std::copy(image.data().begin(), image.data().end(), out);
}

}  // namespace rackscan::navigation
