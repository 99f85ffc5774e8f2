// rackscan-eval vehicles --seed S --scenario open|occluded|crowded [--virtual-scan improved|original]
//   [--scans N] [--keep-out none|racks|layout] [--vehicle-length M --vehicle-width M] [--max-misses N]
//   [--max-velocity-change MPS] [--detector-seed N] [--details] [--trace-dir DIR] --json
// (--details: false_positive_details and miss_details, what lay near each false positive and each miss, and
// true_positive_details, each match's errors and the kind of vehicle it matched; --keep-out: the static map's
// zones the detector gets, racks the rack footprints, layout those and the outside of the floor, the walls)
//
// Runs the simulator library in process (services/simulator/simulator.h) and the vehicle detector on every
// lidar frame of agv-1, and scores the detections against the simulator's ground truth of every other moving
// vehicle (README.md, "Service", "The vehicles evaluation").

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "services/simulator/simulator.h"
#include "services/vehicle_detection/options.h"
#include "services/vehicle_detection/vehicle_detector.h"
#include "tests/eval/eval_json.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr double kMatchRadiusM = 1.0;          // A detection within this of a moving truth vehicle is a TP.
// Truth vehicles at least this fast are moving and must be found; slower ones are parked, and a detection on
// one (or on nothing) is a false positive: the definition. Until 2026-12-25 (tenth session) vehicles
// between 0.1 and 0.5 m/s were scored neither way, which raised recall by about 0.005 and recall_occluded by
// about 0.01 (found in review; services/vehicle_detection/README.md).
constexpr double kMovingSpeedMps = 0.1;
constexpr int kMinObservedPoints = 10;         // Truth vehicles with fewer lidar returns are not observable.
constexpr int kVirtualSegments = 720;          // Azimuth segments of the occlusion test (as the virtual scan).
constexpr double kObstacleMinZM = 0.2;         // Returns below this (base_link z) count as floor.
constexpr double kDegPerRad = 180.0 / M_PI;
constexpr double kScanPeriodS = 0.1;           // The simulator's lidar rate is 10 Hz.
// Observed moving vehicles whose centre is within this of agv-1's also count for recall_near: the ones its
// safety check needs most (a forklift beside the AGV).
constexpr double kNearRangeM = 3.0;
// Lower edges of the truth-speed bands of recall_by_speed, m/s (the first is kMovingSpeedMps).
constexpr double kSpeedBandLowMps[] = {kMovingSpeedMps, 1.0, 2.0};
constexpr int kDefaultScans = 150;
constexpr char kAgvId[] = "agv-1";

struct Scenario {
  int num_vehicles = 2;
  bool parked = false;  // true: agv-1 stops at its start pose on the route; false: follows the sweep route.
  // The body of the vehicle looping around the low pallet row (sim::WarehouseOptions::low_row_vehicle).
  sim::VehicleKind low_row_vehicle = sim::VehicleKind::kCart;
};

// `occluded`: agv-1 stands at the start of aisle 1, beside the low pallet row, and a forklift loops around that
// row, so that for part of its loop the pallet stacks (0.7-1.2 m) hide it in the xy plane and the lidar sees its
// 2.2 m body over them: the paper's case. Until 2026-12-25 (eleventh session) that loop was a cart's, 0.9 m
// high, which the stacks hide from the lidar altogether, and the scenario's occlusions were nearly all racks.
absl::StatusOr<Scenario> ScenarioFor(const std::string& name) {
  if (name == "open") return Scenario{2, false};
  if (name == "occluded") return Scenario{4, true, sim::VehicleKind::kForklift};
  if (name == "crowded") return Scenario{8, false};
  return absl::InvalidArgumentError("--scenario must be one of open, occluded, crowded; got '" + name + "'");
}

// Per truth vehicle in one frame: lidar returns on it, and whether it is fully occluded in the xy plane. In
// every azimuth segment where the lidar sees the vehicle some obstacle return of another object lies nearer, so
// the original virtual scan (nearest range per segment) cannot see it (`fully_occluded_any`). When, moreover,
// every such nearer return is lower than the vehicle's highest return in that segment, it is hidden by lower
// objects that the lidar sees over (`fully_occluded`, the recall_occluded). A vehicle that some segment
// sees only past a taller object, mostly a rack seen through between its beams, is fully occluded by the first
// test but not by the second. Until 2026-12-25 (eleventh session) recall_occluded used the first test (found in
// review). Ranges are taken from the base_link origin.
struct Visibility {
  int points = 0;
  bool fully_occluded = false;      // by lower objects only
  bool fully_occluded_any = false;  // by anything
};

std::map<int32_t, Visibility> VisibilityOf(const PointCloud& cloud) {
  struct Return {
    double range_m;
    double z_m;
    int32_t id;
  };
  std::vector<std::vector<Return>> returns_by_segment(kVirtualSegments);
  std::map<int32_t, Visibility> result;
  if (cloud.object_ids.size() != cloud.points.size()) return result;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const CloudPoint& p = cloud.points[i];
    if (p.z < kObstacleMinZM) continue;
    double azimuth = std::atan2(p.y, p.x);
    if (azimuth < 0) azimuth += 2 * M_PI;
    const int segment = std::min(kVirtualSegments - 1, static_cast<int>(azimuth / (2 * M_PI) * kVirtualSegments));
    const int32_t id = cloud.object_ids[i];
    returns_by_segment[segment].push_back({std::hypot(p.x, p.y), p.z, id});
    if (id >= 0) ++result[id].points;
  }
  for (auto& [id, visibility] : result) visibility.fully_occluded = visibility.fully_occluded_any = true;
  for (const std::vector<Return>& returns : returns_by_segment) {
    // Each vehicle seen here: its nearest range and highest return in this segment.
    std::map<int32_t, std::pair<double, double>> nearest_and_top;
    for (const Return& r : returns) {
      if (r.id < 0) continue;
      auto [it, inserted] = nearest_and_top.try_emplace(r.id, r.range_m, r.z_m);
      if (!inserted) {
        it->second.first = std::min(it->second.first, r.range_m);
        it->second.second = std::max(it->second.second, r.z_m);
      }
    }
    for (const auto& [id, nearest_top] : nearest_and_top) {
      const auto [nearest_m, top_m] = nearest_top;
      bool something_nearer = false;
      bool all_nearer_lower = true;
      for (const Return& r : returns) {
        if (r.id == id || r.range_m >= nearest_m) continue;
        something_nearer = true;
        if (r.z_m >= top_m) all_nearer_lower = false;
      }
      if (!something_nearer) result[id].fully_occluded_any = false;
      if (!something_nearer || !all_nearer_lower) result[id].fully_occluded = false;
    }
  }
  return result;
}

// --trace-dir: one top-down PNG per scan around agv-1 (north up, map frame): obstacle returns grey, new bins
// of the scan difference red, moving truth vehicles blue and parked ones dark blue (their own footprints),
// detections green, agv-1 white.
constexpr double kTraceHalfSideM = 15.0;
constexpr double kTracePixelsPerM = 25.0;

void WriteTrace(const std::filesystem::path& dir, int scan, const sim::SensorFrame& frame,
                const VehicleDetector& detector, const DetectionResult& result) {
  const int side = static_cast<int>(2 * kTraceHalfSideM * kTracePixelsPerM);
  cv::Mat image(side, side, CV_8UC3, cv::Scalar(0, 0, 0));
  const Pose2& agv = frame.localization_pose;
  auto pixel = [&](double x_m, double y_m) {
    return cv::Point(static_cast<int>((x_m - agv.x_m + kTraceHalfSideM) * kTracePixelsPerM),
                     static_cast<int>((kTraceHalfSideM - (y_m - agv.y_m)) * kTracePixelsPerM));
  };
  auto rectangle = [&](const Pose2& pose, double length_m, double width_m, const cv::Scalar& colour) {
    std::vector<cv::Point> corners;
    for (const auto& [u, v] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}) {
      const Eigen::Vector2d corner = pose.Apply(Eigen::Vector2d(0.5 * u * length_m, 0.5 * v * width_m));
      corners.push_back(pixel(corner.x(), corner.y()));
    }
    cv::polylines(image, corners, /*isClosed=*/true, colour, 1);
  };
  for (const CloudPoint& p : frame.lidar.points) {
    if (p.z < kObstacleMinZM) continue;
    const Eigen::Vector2d xy = agv.Apply(Eigen::Vector2d(p.x, p.y));
    const cv::Point q = pixel(xy.x(), xy.y());
    if (q.x >= 0 && q.y >= 0 && q.x < side && q.y < side) image.at<cv::Vec3b>(q) = cv::Vec3b(110, 110, 110);
  }
  if (const ScanDifference* difference = detector.last_difference()) {
    for (const ChangedBin& change : difference->changes) {
      if (change.type == ChangeType::kNew) cv::circle(image, pixel(change.map_xy_m.x(), change.map_xy_m.y()), 2,
                                                      cv::Scalar(0, 0, 255), cv::FILLED);
    }
  }
  for (const sim::VehicleState& truth : frame.truth.vehicles) {
    const bool moving = truth.velocity_mps.norm() >= kMovingSpeedMps;
    rectangle(truth.pose, truth.size_m.x(), truth.size_m.y(), moving ? cv::Scalar(255, 128, 0) : cv::Scalar(120, 40, 0));
  }
  for (const DynamicVehicle& vehicle : result.vehicles) {
    rectangle(vehicle.pose_map, vehicle.length_m, vehicle.width_m, cv::Scalar(0, 255, 0));
  }
  cv::circle(image, pixel(agv.x_m, agv.y_m), 4, cv::Scalar(255, 255, 255), cv::FILLED);
  char name[32];
  std::snprintf(name, sizeof(name), "scan_%04d.png", scan);
  cv::imwrite((dir / name).string(), image);
}

int Fail(const absl::Status& status) {
  std::cerr << "vehicles: " << status << "\n";
  return 1;
}

int RunVehiclesEval(const eval::EvalArgs& args) {
  const absl::StatusOr<int64_t> seed = args.GetSeed("seed", 1);
  const std::string scenario_name = args.GetString("scenario", "open");
  const std::string virtual_scan = args.GetString("virtual-scan", "improved");
  const absl::StatusOr<int64_t> scans = args.GetInt("scans", kDefaultScans);
  const bool json = args.GetBool("json");
  const bool with_details = args.GetBool("details");
  const std::string trace_dir = args.GetString("trace-dir", "");
  const std::string keep_out = args.GetString("keep-out", "none");
  // The model's size; 0 keeps the forklift preset's (as the service's vehicle_length_m / vehicle_width_m).
  const absl::StatusOr<double> vehicle_length_m = args.GetDouble("vehicle-length", 0.0);
  const absl::StatusOr<double> vehicle_width_m = args.GetDouble("vehicle-width", 0.0);
  // Scans a confirmed track lives on unseen (not reported) before it is dropped; -1 keeps the preset's.
  const absl::StatusOr<int64_t> max_misses = args.GetInt("max-misses", -1);
  // Motion consistency: the velocity change a tentative track may show on its next scan, m/s; 0 keeps the preset's.
  const absl::StatusOr<double> max_velocity_change_mps = args.GetDouble("max-velocity-change", 0.0);
  // The detector's samplers' seed, by default the scenario's --seed. Another value gives a null run: the same
  // world and detector with other random draws, which shows how far a run moves by chance alone.
  const absl::StatusOr<int64_t> detector_seed = args.GetSeed("detector-seed", seed.ok() ? *seed : 1);
  for (const absl::Status& status : {seed.status(), scans.status(), detector_seed.status(), vehicle_length_m.status(),
                                     vehicle_width_m.status(), max_misses.status(), max_velocity_change_mps.status(),
                                     args.Finish()}) {
    if (!status.ok()) return Fail(status);
  }
  if (*scans < 3) return Fail(absl::InvalidArgumentError("--scans must be at least 3"));
  if (!trace_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(trace_dir, error);
    if (error) return Fail(absl::InvalidArgumentError("--trace-dir " + trace_dir + ": " + error.message()));
  }
  absl::StatusOr<Scenario> scenario = ScenarioFor(scenario_name);
  if (!scenario.ok()) return Fail(scenario.status());

  sim::SimulatorOptions sim_options;
  sim_options.seed = static_cast<uint64_t>(*seed);
  sim_options.warehouse = sim::WarehousePreset::kSmall;
  sim::WarehouseOptions warehouse = sim::OptionsForPreset(sim::WarehousePreset::kSmall);
  warehouse.num_vehicles = scenario->num_vehicles;
  warehouse.low_row_vehicle = scenario->low_row_vehicle;
  sim_options.warehouse_options = warehouse;
  sim_options.camera_rate_hz = 0.0;
  sim_options.lidar_rate_hz = 1.0 / kScanPeriodS;
  sim_options.lidar.with_object_ids = true;
  auto simulator = sim::Simulator::Create(sim_options);
  if (!simulator.ok()) return Fail(simulator.status());
  DetectorOptions detector_options = WarehouseForkliftOptions();
  if (virtual_scan == "improved") {
    detector_options.virtual_scan.type = VirtualScanType::kImproved;
  } else if (virtual_scan == "original") {
    detector_options.virtual_scan.type = VirtualScanType::kOriginal;
  } else {
    return Fail(absl::InvalidArgumentError("--virtual-scan must be improved or original; got '" + virtual_scan + "'"));
  }
  detector_options.seed = static_cast<uint64_t>(*detector_seed);
  if (*vehicle_length_m != 0.0) detector_options.model.length_m = *vehicle_length_m;
  if (*vehicle_width_m != 0.0) detector_options.model.width_m = *vehicle_width_m;
  if (*max_misses >= 0) detector_options.tracker.max_misses = static_cast<int>(*max_misses);
  if (*max_velocity_change_mps != 0.0) detector_options.motion.max_velocity_change_mps = *max_velocity_change_mps;
  if (keep_out == "racks" || keep_out == "layout") {
    for (const sim::RackRow& rack : (*simulator)->warehouse().racks) {
      detector_options.keep_out_zones.push_back(KeepOutZoneOf(rack.footprint));
    }
  } else if (keep_out != "none") {
    return Fail(absl::InvalidArgumentError("--keep-out must be layout, racks or none; got '" + keep_out + "'"));
  }
  if (keep_out == "layout") {
    const Eigen::Vector2d& floor_min = (*simulator)->warehouse().static_scene.floor_min_m;
    const Eigen::Vector2d& floor_max = (*simulator)->warehouse().static_scene.floor_max_m;
    for (const KeepOutZone& wall : KeepOutZonesOutsideFloor(floor_min, floor_max)) {
      detector_options.keep_out_zones.push_back(wall);
    }
    detector_options.floor = FloorRectangle{floor_min, floor_max};
    for (const Cuboid& column : (*simulator)->warehouse().columns) {
      detector_options.keep_out_zones.push_back(KeepOutZoneOf(column));
    }
  }
  auto detector = VehicleDetector::Create(detector_options);
  if (!detector.ok()) return Fail(detector.status());

  if (scenario->parked) {
    if (absl::Status status = (*simulator)->SetDriveCommand(kAgvId, kinematics::DriveCommand{}); !status.ok()) {
      return Fail(status);
    }
  }

  int true_positives = 0, false_positives = 0, observed = 0, observed_found = 0;
  int occluded = 0, occluded_found = 0;          // by lower objects (the recall_occluded)
  int occluded_any = 0, occluded_any_found = 0;  // by anything, racks included
  int near = 0, near_found = 0;
  // Per speed band of kSpeedBandLowMps: observed moving vehicles and those found.
  constexpr size_t kSpeedBands = std::size(kSpeedBandLowMps);
  std::array<int, kSpeedBands> observed_in_band{};
  std::array<int, kSpeedBands> found_in_band{};
  double position_sq = 0, heading_sq = 0, velocity_sq = 0;
  double detector_ms = 0;
  int processed = 0;
  nlohmann::json false_positive_details = nlohmann::json::array();
  nlohmann::json miss_details = nlohmann::json::array();
  nlohmann::json true_positive_details = nlohmann::json::array();
  // The simulator gives agv-1 a lidar frame every step; steps without one beyond this mean it gives none.
  constexpr int kMaxStepsWithoutAScan = 100;
  int steps_without_a_scan = 0;
  while (processed < *scans) {
    absl::StatusOr<std::vector<sim::SensorFrame>> frames = (*simulator)->Step(kScanPeriodS);
    if (!frames.ok()) return Fail(frames.status());
    const int processed_before = processed;
    for (const sim::SensorFrame& frame : *frames) {
      if (frame.vehicle_id != kAgvId || !frame.has_lidar || processed >= *scans) continue;
      const auto start = std::chrono::steady_clock::now();
      absl::StatusOr<DetectionResult> result =
          (*detector)->ProcessScan(frame.lidar, frame.localization_pose, frame.stamp_s);
      detector_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      if (!result.ok()) return Fail(result.status());
      if (!trace_dir.empty()) WriteTrace(trace_dir, processed, frame, **detector, *result);
      ++processed;

      std::vector<const sim::VehicleState*> moving;
      for (const sim::VehicleState& truth : frame.truth.vehicles) {
        if (truth.velocity_mps.norm() >= kMovingSpeedMps) moving.push_back(&truth);
      }
      std::vector<bool> matched(moving.size(), false);
      for (const DynamicVehicle& detection : result->vehicles) {
        int best = -1;
        double best_distance = kMatchRadiusM;
        for (size_t j = 0; j < moving.size(); ++j) {
          if (matched[j]) continue;
          const double distance = std::hypot(detection.pose_map.x_m - moving[j]->pose.x_m,
                                             detection.pose_map.y_m - moving[j]->pose.y_m);
          if (distance <= best_distance) {
            best_distance = distance;
            best = static_cast<int>(j);
          }
        }
        if (best < 0) {
          ++false_positives;
          if (with_details) {
            // What the false positive lies on: the nearest truth vehicle (moving or parked), its distance and its
            // speed (within kMatchRadiusM and at least kMovingSpeedMps: another detection had matched it).
            double nearest_vehicle_m = -1;
            int32_t nearest_vehicle_id = -1;
            double nearest_vehicle_speed_mps = 0.0;
            for (const sim::VehicleState& truth : frame.truth.vehicles) {
              const double distance = std::hypot(detection.pose_map.x_m - truth.pose.x_m,
                                                 detection.pose_map.y_m - truth.pose.y_m);
              if (nearest_vehicle_m < 0 || distance < nearest_vehicle_m) {
                nearest_vehicle_m = distance;
                nearest_vehicle_id = truth.id;
                nearest_vehicle_speed_mps = truth.velocity_mps.norm();
              }
            }
            false_positive_details.push_back(
                {{"scan", processed - 1}, {"track", detection.id}, {"x_m", detection.pose_map.x_m},
                 {"y_m", detection.pose_map.y_m}, {"speed_mps", detection.velocity_map_mps.norm()},
                 {"age_scans", detection.age_scans}, {"nearest_vehicle_id", nearest_vehicle_id},
                 {"nearest_vehicle_m", nearest_vehicle_m}, {"nearest_vehicle_speed_mps", nearest_vehicle_speed_mps},
                 {"from_ego_m", std::hypot(detection.pose_map.x_m - frame.localization_pose.x_m,
                                           detection.pose_map.y_m - frame.localization_pose.y_m)}});
          }
          continue;
        }
        matched[best] = true;
        ++true_positives;
        const sim::VehicleState& truth = *moving[best];
        position_sq += best_distance * best_distance;
        // The heading is compared modulo pi: a rectangle's heading is ambiguous by pi and the detector reports
        // it along the velocity, the simulator along the body axis (a reversing vehicle differs by pi).
        double heading = std::abs(WrapAngleRad(detection.pose_map.yaw_rad - truth.pose.yaw_rad));
        heading = std::min(heading, M_PI - heading) * kDegPerRad;
        heading_sq += heading * heading;
        const double velocity_error_mps = (detection.velocity_map_mps - truth.velocity_mps).norm();
        velocity_sq += velocity_error_mps * velocity_error_mps;
        if (with_details) {
          // The centre's error in the truth vehicle's body frame: along its heading (+ = ahead) and across it.
          const double dx = detection.pose_map.x_m - truth.pose.x_m;
          const double dy = detection.pose_map.y_m - truth.pose.y_m;
          const double cos_yaw = std::cos(truth.pose.yaw_rad), sin_yaw = std::sin(truth.pose.yaw_rad);
          true_positive_details.push_back(
              {{"scan", processed - 1}, {"track", detection.id}, {"vehicle_id", truth.id}, {"kind", truth.kind},
               {"x_m", detection.pose_map.x_m}, {"y_m", detection.pose_map.y_m},
               {"position_error_m", best_distance}, {"error_ahead_m", cos_yaw * dx + sin_yaw * dy},
               {"error_left_m", -sin_yaw * dx + cos_yaw * dy}, {"heading_error_deg", heading},
               {"velocity_error_mps", velocity_error_mps}, {"yaw_deg", detection.pose_map.yaw_rad * kDegPerRad},
               {"truth_yaw_deg", truth.pose.yaw_rad * kDegPerRad},
               {"velocity_mps", {detection.velocity_map_mps.x(), detection.velocity_map_mps.y()}},
               {"truth_velocity_mps", {truth.velocity_mps.x(), truth.velocity_mps.y()}},
               {"age_scans", detection.age_scans}});
        }
      }
      const std::map<int32_t, Visibility> visibility = VisibilityOf(frame.lidar);
      for (size_t j = 0; j < moving.size(); ++j) {
        const auto it = visibility.find(moving[j]->id);
        if (it == visibility.end() || it->second.points < kMinObservedPoints) continue;
        ++observed;
        if (matched[j]) ++observed_found;
        if (with_details && !matched[j]) {
          // What the miss was: its speed, range and points, and the nearest detection (any, matched or not).
          double nearest_detection_m = -1;
          for (const DynamicVehicle& detection : result->vehicles) {
            const double distance = std::hypot(detection.pose_map.x_m - moving[j]->pose.x_m,
                                               detection.pose_map.y_m - moving[j]->pose.y_m);
            if (nearest_detection_m < 0 || distance < nearest_detection_m) nearest_detection_m = distance;
          }
          double nearest_other_vehicle_m = -1;
          for (const sim::VehicleState& other : frame.truth.vehicles) {
            if (other.id == moving[j]->id) continue;
            const double distance = std::hypot(other.pose.x_m - moving[j]->pose.x_m, other.pose.y_m - moving[j]->pose.y_m);
            if (nearest_other_vehicle_m < 0 || distance < nearest_other_vehicle_m) nearest_other_vehicle_m = distance;
          }
          miss_details.push_back(
              {{"scan", processed - 1}, {"vehicle_id", moving[j]->id}, {"speed_mps", moving[j]->velocity_mps.norm()},
               {"range_m", std::hypot(moving[j]->pose.x_m - frame.localization_pose.x_m,
                                      moving[j]->pose.y_m - frame.localization_pose.y_m)},
               {"x_m", moving[j]->pose.x_m}, {"y_m", moving[j]->pose.y_m},
               {"yaw_deg", moving[j]->pose.yaw_rad * kDegPerRad}, {"kind", moving[j]->kind},
               {"points", it->second.points}, {"fully_occluded", it->second.fully_occluded},
               {"fully_occluded_any", it->second.fully_occluded_any},
               {"nearest_detection_m", nearest_detection_m}, {"nearest_other_vehicle_m", nearest_other_vehicle_m}});
        }
        const double speed = moving[j]->velocity_mps.norm();
        size_t band = 0;
        while (band + 1 < kSpeedBands && speed >= kSpeedBandLowMps[band + 1]) ++band;
        ++observed_in_band[band];
        if (matched[j]) ++found_in_band[band];
        if (std::hypot(moving[j]->pose.x_m - frame.localization_pose.x_m,
                       moving[j]->pose.y_m - frame.localization_pose.y_m) <= kNearRangeM) {
          ++near;
          if (matched[j]) ++near_found;
        }
        if (it->second.fully_occluded_any) {
          ++occluded_any;
          if (matched[j]) ++occluded_any_found;
        }
        if (it->second.fully_occluded) {
          ++occluded;
          if (matched[j]) ++occluded_found;
        }
      }
    }
    steps_without_a_scan = processed > processed_before ? 0 : steps_without_a_scan + 1;
    if (steps_without_a_scan > kMaxStepsWithoutAScan) {
      return Fail(absl::InternalError(absl::StrCat("the simulator gave ", kAgvId, " no lidar scan in ",
                                                   kMaxStepsWithoutAScan, " steps (", processed, " scans so far)")));
    }
  }

  const auto ratio = eval::Ratio;
  auto rms = [](double sum_sq, int count) -> nlohmann::json {
    if (count <= 0) return nullptr;
    return std::sqrt(sum_sq / count);
  };
  nlohmann::json summary;
  summary["scenario"] = scenario_name;
  summary["virtual_scan"] = virtual_scan;
  summary["keep_out"] = keep_out;
  summary["scans"] = processed;
  summary["detections"] = true_positives + false_positives;
  summary["true_positives"] = true_positives;
  summary["false_positives"] = false_positives;
  summary["observed_moving_vehicles"] = observed;
  summary["observed_fully_occluded"] = occluded;
  summary["observed_fully_occluded_any"] = occluded_any;
  summary["precision"] = ratio(true_positives, true_positives + false_positives);
  summary["recall"] = ratio(observed_found, observed);
  summary["recall_occluded"] = ratio(occluded_found, occluded);
  summary["recall_occluded_any"] = ratio(occluded_any_found, occluded_any);
  summary["observed_near"] = near;
  summary["recall_near"] = ratio(near_found, near);
  nlohmann::json by_speed = nlohmann::json::array();
  for (size_t band = 0; band < kSpeedBands; ++band) {
    by_speed.push_back({{"from_mps", kSpeedBandLowMps[band]},
                        {"to_mps", band + 1 < kSpeedBands ? nlohmann::json(kSpeedBandLowMps[band + 1]) : nullptr},
                        {"observed", observed_in_band[band]},
                        {"recall", ratio(found_in_band[band], observed_in_band[band])}});
  }
  summary["recall_by_speed"] = by_speed;
  summary["position_rmse_m"] = rms(position_sq, true_positives);
  summary["heading_rmse_deg"] = rms(heading_sq, true_positives);
  summary["velocity_rmse_mps"] = rms(velocity_sq, true_positives);
  summary["ms_per_scan"] = detector_ms / processed;
  summary["seed"] = *seed;
  summary["detector_seed"] = *detector_seed;
  if (with_details) {
    summary["false_positive_details"] = false_positive_details;
    summary["miss_details"] = miss_details;
    summary["true_positive_details"] = true_positive_details;
  }
  if (json) {
    std::cout << summary.dump() << "\n";
  } else {
    std::cout << summary.dump(2) << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace rackscan::vehicle_detection

RACKSCAN_EVAL_SUBCOMMAND("vehicles", "dynamic vehicle detection in the simulated warehouse: precision, recall",
                         rackscan::vehicle_detection::RunVehiclesEval);
