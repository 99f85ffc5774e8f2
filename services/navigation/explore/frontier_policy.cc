#include "services/navigation/explore/frontier_policy.h"

#include <algorithm>
#include <deque>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace rackscan::navigation {
namespace {

constexpr uint8_t kUnknown = 0;
constexpr uint8_t kFree = 1;
constexpr uint8_t kOccupied = 2;
// An ego pixel above this value is set.
constexpr float kPixelOnThreshold = 0.5f;
// Collision checks per rollout.
constexpr int kRolloutSubsteps = 4;
constexpr double kSqrt2 = 1.4142135623730951;

class FrontierPolicy : public ExplorationPolicy {
 public:
  FrontierPolicy(const FrontierPolicyOptions& options, const kinematics::BicycleModel& model)
      : options_(options), model_(model) {}

  absl::StatusOr<int> ChooseAction(const ExplorationInput& input) override {
    if (absl::Status s = ValidateExplorationInput(input, options_.ego); !s.ok()) return s;
    if (grid_.empty()) InitGrid(input.pose);
    UpdateMap(*input.ego, input.pose);
    BuildWindow(input.pose);
    std::vector<Eigen::Vector2d> path = PlanToClosestGoal(*input.ego, input.pose);
    TrackProgress(path, input.pose);
    TrackStagnation(path, input.pose);
    return FollowPath(path, input);
  }

  void Reset() override {
    grid_.clear();
    window_clearance_.release();
    reversing_ = false;
    hold_steps_left_ = 0;
    blacklist_.clear();
    goal_ = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    best_goal_distance_m_ = std::numeric_limits<double>::infinity();
    steps_without_progress_ = 0;
    recent_positions_.clear();
  }

  std::string Name() const override { return "frontier"; }

 private:
  // A goal the vehicle gets no closer to for stuck_steps steps is given up: goals near it are skipped.
  void TrackProgress(const std::vector<Eigen::Vector2d>& path, const Pose2& pose) {
    if (path.empty()) return;
    const Eigen::Vector2d goal = path.back();
    const double distance = (goal - Eigen::Vector2d(pose.x_m, pose.y_m)).norm();
    if ((goal - goal_).norm() > options_.blacklist_radius_m || distance < best_goal_distance_m_ - options_.progress_m) {
      if ((goal - goal_).norm() > options_.blacklist_radius_m) best_goal_distance_m_ = distance;
      best_goal_distance_m_ = std::min(best_goal_distance_m_, distance);
      goal_ = goal;
      steps_without_progress_ = 0;
      return;
    }
    if (++steps_without_progress_ >= options_.stuck_steps) {
      blacklist_.push_back(goal);
      steps_without_progress_ = 0;
      best_goal_distance_m_ = std::numeric_limits<double>::infinity();
    }
  }

  // A vehicle that stays within stagnation_radius_m for stagnation_steps steps (a manoeuvre that undoes
  // itself, or goals that take turns) gives up the goal it is heading for, whatever the goal tracking says.
  void TrackStagnation(const std::vector<Eigen::Vector2d>& path, const Pose2& pose) {
    const Eigen::Vector2d position(pose.x_m, pose.y_m);
    recent_positions_.push_back(position);
    if (static_cast<int>(recent_positions_.size()) <= options_.stagnation_steps) return;
    recent_positions_.pop_front();
    const Eigen::Vector2d& oldest = recent_positions_.front();
    for (const Eigen::Vector2d& p : recent_positions_) {
      if ((p - oldest).norm() > options_.stagnation_radius_m) return;
    }
    if (!path.empty()) blacklist_.push_back(path.back());
    hold_steps_left_ = 0;
    reversing_ = false;
    recent_positions_.clear();
  }

  bool Blacklisted(const Eigen::Vector2d& point) const {
    for (const Eigen::Vector2d& b : blacklist_) {
      if ((b - point).squaredNorm() < options_.blacklist_radius_m * options_.blacklist_radius_m) return true;
    }
    return false;
  }

  void InitGrid(const Pose2& pose) {
    cells_ = std::max(1, static_cast<int>(std::ceil(options_.map_size_m / options_.cell_size_m)));
    origin_ = Eigen::Vector2d(pose.x_m, pose.y_m) - Eigen::Vector2d::Constant(0.5 * cells_ * options_.cell_size_m);
    grid_.assign(static_cast<size_t>(cells_) * cells_, kUnknown);
  }

  bool CellOf(const Eigen::Vector2d& world, int* ix, int* iy) const {
    const double fx = (world.x() - origin_.x()) / options_.cell_size_m;
    const double fy = (world.y() - origin_.y()) / options_.cell_size_m;
    if (!(fx >= 0 && fy >= 0 && fx < cells_ && fy < cells_)) return false;
    *ix = static_cast<int>(fx);
    *iy = static_cast<int>(fy);
    return true;
  }
  uint8_t& At(int ix, int iy) { return grid_[static_cast<size_t>(iy) * cells_ + ix]; }
  Eigen::Vector2d CellCenter(int ix, int iy) const {
    return origin_ + Eigen::Vector2d((ix + 0.5) * options_.cell_size_m, (iy + 0.5) * options_.cell_size_m);
  }

  void UpdateMap(const EgoImage& ego, const Pose2& pose) {
    const int size = options_.ego.size_px;
    const double mpp = options_.ego.metres_per_pixel;
    int ix = 0;
    int iy = 0;
    for (int row = 0; row < size; ++row) {
      for (int column = 0; column < size; ++column) {
        if (ego.at(EgoImage::kObstacles, row, column) > kPixelOnThreshold &&
            CellOf(ego.PixelToWorld(row, column), &ix, &iy)) {
          At(ix, iy) = kOccupied;
        }
      }
    }
    const double half = size / 2.0;
    const double max_range_m = std::min(options_.free_range_m, half * mpp);
    const double step_m = 0.5 * std::min(options_.cell_size_m, mpp);
    const double c = std::cos(pose.yaw_rad);
    const double s = std::sin(pose.yaw_rad);
    for (int k = 0; k < options_.rays; ++k) {
      const double angle = 2.0 * M_PI * k / options_.rays;
      const double dx = std::cos(angle);
      const double dy = std::sin(angle);
      for (double r = 0.0; r <= max_range_m; r += step_m) {
        const double vx = dx * r;
        const double vy = dy * r;
        const int row = static_cast<int>(std::floor(half - vx / mpp));
        const int column = static_cast<int>(std::floor(half - vy / mpp));
        if (row < 0 || column < 0 || row >= size || column >= size) break;
        if (ego.at(EgoImage::kObstacles, row, column) > kPixelOnThreshold) break;
        const Eigen::Vector2d world(pose.x_m + c * vx - s * vy, pose.y_m + s * vx + c * vy);
        if (CellOf(world, &ix, &iy) && At(ix, iy) != kOccupied) At(ix, iy) = kFree;
      }
    }
  }

  // The clearance field of the planning window around the vehicle (unknown counts as not occupied).
  void BuildWindow(const Pose2& pose) {
    const int half_cells = static_cast<int>(std::ceil(0.5 * options_.planning_window_m / options_.cell_size_m));
    int cx = 0;
    int cy = 0;
    CellOf(Eigen::Vector2d(pose.x_m, pose.y_m), &cx, &cy);
    win_x0_ = std::max(0, cx - half_cells);
    win_y0_ = std::max(0, cy - half_cells);
    win_w_ = std::min(cells_, cx + half_cells + 1) - win_x0_;
    win_h_ = std::min(cells_, cy + half_cells + 1) - win_y0_;
    cv::Mat not_occupied(win_h_, win_w_, CV_8UC1);
    for (int y = 0; y < win_h_; ++y) {
      for (int x = 0; x < win_w_; ++x) {
        not_occupied.at<uint8_t>(y, x) = At(win_x0_ + x, win_y0_ + y) == kOccupied ? 0 : 255;
      }
    }
    cv::Mat distance_px;
    cv::distanceTransform(not_occupied, distance_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    window_clearance_ = distance_px * options_.cell_size_m;
  }

  // Clearance at a world point in metres; +inf outside the window (nothing known there).
  double ClearanceAt(const Eigen::Vector2d& world) const {
    int ix = 0;
    int iy = 0;
    if (!CellOf(world, &ix, &iy)) return std::numeric_limits<double>::infinity();
    const int x = ix - win_x0_;
    const int y = iy - win_y0_;
    if (x < 0 || y < 0 || x >= win_w_ || y >= win_h_) return std::numeric_limits<double>::infinity();
    return window_clearance_.at<float>(y, x);
  }

  std::vector<Eigen::Vector2d> PlanToClosestGoal(const EgoImage& ego, const Pose2& pose) {
    const int n = win_w_ * win_h_;
    std::vector<uint8_t> explore_target(static_cast<size_t>(n), 0);
    const int size = options_.ego.size_px;
    int ix = 0;
    int iy = 0;
    for (int row = 0; row < size; ++row) {
      for (int column = 0; column < size; ++column) {
        if (ego.at(EgoImage::kExploreAreas, row, column) <= kPixelOnThreshold) continue;
        if (!CellOf(ego.PixelToWorld(row, column), &ix, &iy)) continue;
        const int x = ix - win_x0_;
        const int y = iy - win_y0_;
        if (x >= 0 && y >= 0 && x < win_w_ && y < win_h_) explore_target[static_cast<size_t>(y * win_w_ + x)] = 1;
      }
    }
    const Eigen::Vector2d position(pose.x_m, pose.y_m);
    int sx = 0;
    int sy = 0;
    if (!CellOf(position, &sx, &sy)) return {};
    sx -= win_x0_;
    sy -= win_y0_;
    std::vector<double> cost(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    std::vector<int> parent(static_cast<size_t>(n), -1);
    using Entry = std::pair<double, int>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
    const int start = sy * win_w_ + sx;
    cost[static_cast<size_t>(start)] = 0.0;
    open.push({0.0, start});
    int goal = -1;
    constexpr int kNeighbours[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
    while (!open.empty()) {
      const auto [c, index] = open.top();
      open.pop();
      if (c > cost[static_cast<size_t>(index)]) continue;
      const int x = index % win_w_;
      const int y = index / win_w_;
      const Eigen::Vector2d center = CellCenter(x + win_x0_, y + win_y0_);
      if (index != start && (center - position).norm() >= options_.min_goal_distance_m &&
          (explore_target[static_cast<size_t>(index)] || IsFrontier(x + win_x0_, y + win_y0_)) &&
          !Blacklisted(center)) {
        goal = index;
        break;
      }
      for (const auto& d : kNeighbours) {
        const int nx = x + d[0];
        const int ny = y + d[1];
        if (nx < 0 || ny < 0 || nx >= win_w_ || ny >= win_h_) continue;
        if (At(nx + win_x0_, ny + win_y0_) != kFree) continue;
        const double clearance = window_clearance_.at<float>(ny, nx);
        const Eigen::Vector2d neighbour = CellCenter(nx + win_x0_, ny + win_y0_);
        if (clearance < options_.inflation_radius_m && (neighbour - position).norm() > options_.escape_radius_m) {
          continue;
        }
        const double penalty =
            options_.soft_clearance_cost * std::max(0.0, options_.soft_clearance_m - clearance) / options_.soft_clearance_m;
        const double step = (d[0] != 0 && d[1] != 0 ? kSqrt2 : 1.0) * (1.0 + penalty);
        const int next = ny * win_w_ + nx;
        if (c + step < cost[static_cast<size_t>(next)]) {
          cost[static_cast<size_t>(next)] = c + step;
          parent[static_cast<size_t>(next)] = index;
          open.push({c + step, next});
        }
      }
    }
    std::vector<Eigen::Vector2d> path;
    for (int index = goal; index >= 0; index = parent[static_cast<size_t>(index)]) {
      path.push_back(CellCenter(index % win_w_ + win_x0_, index / win_w_ + win_y0_));
    }
    std::reverse(path.begin(), path.end());
    return path;
  }

  bool IsFrontier(int ix, int iy) {
    if (At(ix, iy) != kFree) return false;
    constexpr int kFour[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    for (const auto& d : kFour) {
      const int nx = ix + d[0];
      const int ny = iy + d[1];
      if (nx >= 0 && ny >= 0 && nx < cells_ && ny < cells_ && At(nx, ny) == kUnknown) return true;
    }
    return false;
  }

  // The smallest footprint margin (clearance minus disc radius) at a pose, metres.
  double FootprintMargin(const Pose2& pose) const {
    return navigation::FootprintMargin(options_.footprint, pose, [this](const Eigen::Vector2d& point) {
      return ClearanceAt(point) - 0.5 * options_.cell_size_m;
    });
  }

  // The smallest footprint margin along the rollout of `action` over `duration_s`.
  double RolloutMargin(const Pose2& pose, const kinematics::DriveCommand& command, double duration_s,
                       Pose2* end) const {
    double margin = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= kRolloutSubsteps; ++k) {
      *end = model_.IntegrateUnchecked(pose, command, duration_s * k / kRolloutSubsteps);
      margin = std::min(margin, FootprintMargin(*end));
    }
    return margin;
  }

  // Safe by this policy's rollout and let through by the vehicle's safety monitor (when the input says).
  bool ActionIsSafe(const ExplorationInput& input, int action) const {
    return SafetyAllows(input, action) && RolloutIsSafe(input.pose, action);
  }

  // Safe over the rollout horizon (the fast action needs more room).
  bool RolloutIsSafe(const Pose2& pose, int action) const {
    const kinematics::DriveCommand command = *kinematics::CommandForAction(action);
    Pose2 end;
    const bool fast = command.speed_mps > kinematics::kSlowSpeedMps;
    const double needed =
        options_.safety_margin_m + (fast ? options_.fast_clearance_m - options_.footprint.radius_m : 0.0);
    return RolloutMargin(pose, command, options_.horizon_s, &end) >= needed;
  }

  // Pure pursuit with the discrete actions: forwards, the action whose curvature is nearest to the pursuit
  // curvature 2 sin(alpha) / distance; a target behind the vehicle (|alpha| > reverse_enter_angle_rad) starts a
  // reversing turn that swings the nose towards it, held until |alpha| < reverse_exit_angle_rad. An unsafe
  // choice is replaced by the safe action whose rollout ends closest to the target.
  absl::StatusOr<int> FollowPath(const std::vector<Eigen::Vector2d>& path, const ExplorationInput& input) {
    const Eigen::Vector2d position(input.pose.x_m, input.pose.y_m);
    const bool have_target = !path.empty();
    Eigen::Vector2d target = have_target ? path.back() : position;
    double remaining_m = 0.0;
    for (size_t i = 0; i < path.size(); ++i) {
      if ((path[i] - position).norm() >= options_.lookahead_m) {
        target = path[i];
        for (size_t j = i + 1; j < path.size(); ++j) remaining_m += (path[j] - path[j - 1]).norm();
        break;
      }
    }
    // A manoeuvre chosen by the fallback is held for a while, so that it is not undone at the next step.
    if (hold_steps_left_ > 0) {
      --hold_steps_left_;
      Pose2 end;
      if (SafetyAllows(input, held_action_) &&
          RolloutMargin(input.pose, *kinematics::CommandForAction(held_action_), options_.control_step_s, &end) >=
              options_.safety_margin_m) {
        return held_action_;
      }
      hold_steps_left_ = 0;
    }
    int preferred = -1;
    if (have_target) {
      const Eigen::Vector2d local = input.pose.Inverse().Apply(target);
      const double alpha = std::atan2(local.y(), local.x());
      const double distance = std::max(local.norm(), 1e-3);
      if (reversing_ && std::abs(alpha) < options_.reverse_exit_angle_rad) reversing_ = false;
      if (!reversing_ && std::abs(alpha) > options_.reverse_enter_angle_rad) reversing_ = true;
      if (reversing_) {
        preferred = static_cast<int>(alpha > 0 ? kinematics::DiscreteAction::kBackwardRightLarge
                                               : kinematics::DiscreteAction::kBackwardLeftLarge);
      } else {
        const double curvature = 2.0 * std::sin(alpha) / distance;
        double best_error = std::numeric_limits<double>::infinity();
        for (int action = 0; action <= static_cast<int>(kinematics::DiscreteAction::kForwardRightLarge); ++action) {
          const double error = std::abs(model_.Curvature(kinematics::CommandForAction(action)->steering_rad) - curvature);
          if (error < best_error) {
            best_error = error;
            preferred = action;
          }
        }
        const int fast = static_cast<int>(kinematics::DiscreteAction::kForwardStraightFast);
        if (preferred == static_cast<int>(kinematics::DiscreteAction::kForwardStraight) &&
            remaining_m >= options_.fast_min_path_m && ActionIsSafe(input, fast)) {
          preferred = fast;
        }
      }
      if (preferred >= 0 && ActionIsSafe(input, preferred)) return preferred;
      // No room to turn forwards: back up on the turn that swings the nose towards the point (a
      // three-point turn), until the point is ahead.
      const int reverse = static_cast<int>(alpha > 0 ? kinematics::DiscreteAction::kBackwardRightLarge
                                                     : kinematics::DiscreteAction::kBackwardLeftLarge);
      if (!reversing_ && ActionIsSafe(input, reverse)) {
        reversing_ = true;
        return reverse;
      }
    }
    // Fallback: the safe action closest to the target (or, without a target, with the most margin).
    int best = -1;
    double best_score = std::numeric_limits<double>::infinity();
    int safest = static_cast<int>(kinematics::DiscreteAction::kForwardStraight);
    double safest_margin = -std::numeric_limits<double>::infinity();
    bool safest_allowed = false;  // by the safety monitor: such an action is preferred whatever its margin
    for (int action = 0; action < kinematics::kNumDiscreteActions; ++action) {
      const kinematics::DriveCommand command = *kinematics::CommandForAction(action);
      Pose2 end;
      const double step_margin = RolloutMargin(input.pose, command, options_.control_step_s, &end);
      const bool allowed = SafetyAllows(input, action);
      if ((allowed && !safest_allowed) || (allowed == safest_allowed && step_margin > safest_margin)) {
        safest_allowed = allowed;
        safest_margin = step_margin;
        safest = action;
      }
      if (!ActionIsSafe(input, action)) continue;
      RolloutMargin(input.pose, command, options_.horizon_s, &end);
      double score = have_target ? (Eigen::Vector2d(end.x_m, end.y_m) - target).norm() : -step_margin;
      if (command.speed_mps < 0.0) score += options_.backward_cost_m;
      if (score < best_score) {
        best_score = score;
        best = action;
      }
    }
    if (best >= 0) {
      held_action_ = best;
      hold_steps_left_ = options_.fallback_hold_steps;
      return best;
    }
    return safest;
  }

  FrontierPolicyOptions options_;
  kinematics::BicycleModel model_;
  std::vector<uint8_t> grid_;
  int cells_ = 0;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  cv::Mat window_clearance_;
  int win_x0_ = 0;
  int win_y0_ = 0;
  int win_w_ = 0;
  int win_h_ = 0;
  bool reversing_ = false;
  std::vector<Eigen::Vector2d> blacklist_;
  std::deque<Eigen::Vector2d> recent_positions_;
  Eigen::Vector2d goal_ = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  double best_goal_distance_m_ = std::numeric_limits<double>::infinity();
  int steps_without_progress_ = 0;
  int held_action_ = 0;
  int hold_steps_left_ = 0;
};

class RandomPolicy : public ExplorationPolicy {
 public:
  explicit RandomPolicy(uint64_t seed) : seed_(seed), rng_(seed) {}
  absl::StatusOr<int> ChooseAction(const ExplorationInput& input) override {
    if (input.ego == nullptr) return absl::InvalidArgumentError("ExplorationInput has no ego image");
    if (absl::Status s = ValidateExplorationInput(input, input.ego->options()); !s.ok()) return s;
    return std::uniform_int_distribution<int>(0, kinematics::kNumDiscreteActions - 1)(rng_);
  }
  void Reset() override { rng_.seed(seed_); }
  std::string Name() const override { return "random"; }

 private:
  uint64_t seed_;
  std::mt19937_64 rng_;
};

}  // namespace

absl::Status ValidateExplorationInput(const ExplorationInput& input, const EgoImageOptions& expected) {
  if (input.ego == nullptr) return absl::InvalidArgumentError("ExplorationInput has no ego image");
  const EgoImageOptions& got = input.ego->options();
  if (got.size_px != expected.size_px || std::abs(got.metres_per_pixel - expected.metres_per_pixel) > 1e-9) {
    return absl::InvalidArgumentError(absl::StrCat("ego image is ", got.size_px, " px of ", got.metres_per_pixel,
                                                   " m, the policy expects ", expected.size_px, " px of ",
                                                   expected.metres_per_pixel, " m"));
  }
  const size_t expected_floats = static_cast<size_t>(EgoImage::kChannels) * expected.size_px * expected.size_px;
  if (input.ego->data().size() != expected_floats) {
    return absl::InvalidArgumentError(absl::StrCat("ego image holds ", input.ego->data().size(), " floats, expected ",
                                                   expected_floats));
  }
  if (input.obstacle_bounds != nullptr) {
    const EgoImageOptions& bounds = input.obstacle_bounds->options();
    const double bounds_width_m = bounds.size_px * bounds.metres_per_pixel;
    const double ego_width_m = got.size_px * got.metres_per_pixel;
    const size_t bounds_floats = static_cast<size_t>(EgoImage::kChannels) * bounds.size_px * bounds.size_px;
    if (bounds.size_px < 2 || std::abs(bounds_width_m - ego_width_m) > 1e-6 ||
        input.obstacle_bounds->data().size() != bounds_floats) {
      return absl::InvalidArgumentError(absl::StrCat("obstacle bounds image is ", bounds.size_px, " px of ",
                                                     bounds.metres_per_pixel, " m, the ego image ", got.size_px,
                                                     " px of ", got.metres_per_pixel,
                                                     " m: they must cover the same area"));
    }
  }
  if (!std::isfinite(input.pose.x_m) || !std::isfinite(input.pose.y_m) || !std::isfinite(input.pose.yaw_rad) ||
      !std::isfinite(input.speed_mps)) {
    return absl::InvalidArgumentError("ExplorationInput pose or speed is not finite");
  }
  for (float value : input.ego->data()) {
    if (!std::isfinite(value)) return absl::InvalidArgumentError("ego image holds a non-finite value");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<ExplorationPolicy>> CreateFrontierPolicy(const FrontierPolicyOptions& options) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(options.kinematics);
  if (!model.ok()) return model.status();
  if (!(options.cell_size_m > 0.0) || !(options.map_size_m >= options.planning_window_m) ||
      !(options.planning_window_m > 0.0) || !(options.free_range_m > 0.0) || options.rays < 4 ||
      !(options.inflation_radius_m >= 0.0) || !(options.soft_clearance_m > 0.0) || !(options.lookahead_m > 0.0) ||
      !(options.horizon_s > 0.0) || !(options.control_step_s > 0.0) || !IsValidFootprint(options.footprint) ||
      options.ego.size_px < 2 || !(options.ego.metres_per_pixel > 0.0) || options.stagnation_steps < 1 ||
      !(options.stagnation_radius_m > 0.0)) {
    return absl::InvalidArgumentError(
        "frontier options: sizes, ranges, radii, lookahead and times must be > 0, rays >= 4, stagnation_steps "
        ">= 1, map_size_m >= planning_window_m, a valid footprint");
  }
  return std::make_unique<FrontierPolicy>(options, *model);
}

std::unique_ptr<ExplorationPolicy> CreateRandomPolicy(uint64_t seed) { return std::make_unique<RandomPolicy>(seed); }

}  // namespace rackscan::navigation
