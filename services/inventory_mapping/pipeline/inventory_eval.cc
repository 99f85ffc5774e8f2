// rackscan-eval inventory: the whole inventory pipeline (Algorithm 1) on a simulated sequence, in process,
// scored against the simulator's ground truth. rackscan-eval table1: the paper's Table 1 ablations.
//
//   rackscan-eval inventory --seed S --warehouse small|medium --agvs N --detector builtin|oracle[:...]|yolo:CFG:WEIGHTS
//                           --tt T --td D --tp high|low --nav route|explore [--policy rl|frontier|random]
//                           [--seconds T] [--frames N] --json
//                           [--max-plane-distance M] [--min-inliers N] [--min-inlier-fraction F]
//                           [--max-view-angle DEG] [--side-margin PX] [--max-rising-behind F]   (single Tp
//                                               thresholds over the preset)
//                           [--overlap-threshold F]                     (the merge test's overlap fraction)
//                           [--min-face-size M] [--max-face-size M] [--plane-fit-attempts N]   (face fitting)
//                           [--min-object-depth M] [--opposite-faces 0|1] [--opposite-face-min-iou F]
//                           [--opposite-partial 0|1]   (one box seen on two faces; 0: the faces' extents
//                                               across compared by intersection over union, not by the
//                                               overlap over the shorter)
//                           [--top-slivers 0|1] [--sliver-max-height-fraction F]   (a face's top strip
//                                               joined to the box it tops)
//                           [--track-cloud pixels|returns] [--min-points N]   (a track's point cloud)
//                           [--sor-mean-k N] [--sor-stddev-multiplier F]   (Statistical Outlier Removal)
//                           [--ignore-support 0|1]   (the inlier fraction leaves out what the face stands on)
//                           [--filter-threads N]   (threads filtering a frame's tracks; the map is the same)
//                           [--map-out FILE]   (the final map and the truth, matched, as JSON, with each
//                                               truth box's track outcomes and uncertainty reasons)
//                           [--tracks-out FILE]   (one CSV line per track and frame: the truth box its 2D box
//                                               matches, its outcome, uncertainty reasons and the measured
//                                               inliers, fraction denominator, distance and view angle,
//                                               and the map object it ended in, 0 when skipped)
//
// --nav route: every AGV follows the simulator's aisle sweep. --nav explore: every AGV is driven by the
// navigation controller in EXPLORE mode (services/navigation/sim_exploration.h: the policy, default rl, on the
// lidar ego image with the obstacle memory, the action shield and the safety check, which also gets the
// vehicle detection library's tracks from the AGV's scans), and the map's uncertain areas are drawn into each ego image after every frame, as the
// inventory service streams them to navigation. The time budget is the same (one sweep's duration unless
// --seconds is given).
//
// Scoring (scoring/map_scoring.h): counted boxes are matched one to one to ground-truth boxes whose centre is
// within 0.5 m in the floor plane and whose height band overlaps, by the optimal assignment (the most matches,
// then the least summed distance); a counted box left unmatched beside an already matched box is a double
// count (and a false positive).
// Recall is over the boxes the route could have seen (visible in at least one frame with at least
// min_visible_fraction). detector_alone_* score per-frame 2D detections at IoU 0.5 against the visible boxes.

#include <array>
#include <chrono>
#include <fstream>
#include <cmath>
#include <iostream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "services/inventory_mapping/detection/box_matching.h"
#include "services/inventory_mapping/detection/oracle_detector.h"
#include "services/inventory_mapping/pipeline/inventory_pipeline.h"
#include "services/inventory_mapping/scoring/map_scoring.h"
#include "services/navigation/sim_exploration.h"
#include "services/simulator/simulator.h"
#include "tests/eval/eval_json.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::inventory {
namespace {

using eval::OrNull;
using eval::Ratio;

// A table cell: the number, or "-" for null.
std::string Cell(const nlohmann::json& value) {
  return value.is_null() ? std::string("-") : absl::StrCat(value.get<double>());
}

constexpr double kDetectorIou = 0.5;
constexpr double kVisibleForRecall = 0.3;
constexpr double kFramePeriodS = 0.1;

struct EvalConfig {
  uint64_t seed = 1;
  std::string warehouse = "small";
  int agvs = 1;
  std::string detector = "oracle";
  double tt = 0.3;
  double td = 0.5;
  std::string tp = "high";
  // Overrides of single Tp thresholds of the preset (NaN = the preset's value), for tuning.
  double max_plane_distance_m = std::nan("");
  double min_inliers = std::nan("");
  double min_inlier_fraction = std::nan("");
  double max_view_angle_deg = std::nan("");
  double image_side_margin_px = std::nan("");
  double max_rising_behind_fraction = std::nan("");
  double overlap_threshold = std::nan("");  // MapCreatorOptions::overlap_threshold override
  double min_face_size_m = std::nan("");     // MapCreatorOptions::min_face_size_m override
  double max_face_size_m = std::nan("");     // MapCreatorOptions::max_face_size_m override
  double plane_fit_attempts = std::nan("");  // MapCreatorOptions::plane_fit_attempts override
  double min_object_depth_m = std::nan("");  // MapCreatorOptions::min_object_depth_m override
  double opposite_faces = std::nan("");      // MapCreatorOptions::merge_opposite_faces override (0 or 1)
  double opposite_face_min_iou = std::nan("");  // MapCreatorOptions::opposite_face_min_iou override
  double opposite_partial = std::nan("");    // MapCreatorOptions::opposite_face_partial_views override (0 or 1)
  double top_slivers = std::nan("");         // MapCreatorOptions::join_top_slivers override (0 or 1)
  double sliver_max_height_fraction = std::nan("");  // MapCreatorOptions::sliver_max_height_fraction override
  std::string track_cloud = "pixels";    // "pixels" or "returns" (PipelineOptions::track_cloud)
  double min_points = std::nan("");          // MapCreatorOptions::min_points override
  double sor_mean_k = std::nan("");          // MapCreatorOptions::sor_mean_k override
  double sor_stddev_multiplier = std::nan("");  // MapCreatorOptions::sor_stddev_multiplier override
  double filter_threads = std::nan("");      // MapCreatorOptions::filter_threads override
  double ignore_support = std::nan("");      // MapCreatorOptions::inlier_fraction_ignores_support override (0|1)
  std::string nav = "route";   // "route" or "explore"
  std::string policy = "rl";   // the exploration policy of --nav explore
  double seconds = 0;  // 0: one pass of the sweep route
  int64_t max_frames = 0;
  std::string map_out_path;  // non-empty: the final map and the truth, matched, as JSON (for diagnosis)
  std::string tracks_out_path;  // non-empty: one CSV line per track and frame (for diagnosis)
};

struct EvalFigures {
  nlohmann::json json;
  bool ok = false;
  std::string error;
};

double RouteLengthM(const std::vector<Eigen::Vector2d>& route) {
  double length = 0;
  for (size_t i = 0; i + 1 < route.size(); ++i) length += (route[i + 1] - route[i]).norm();
  if (route.size() > 2) length += (route.front() - route.back()).norm();
  return length;
}

nlohmann::json CuboidJson(const Cuboid& cuboid) {
  return {{"center_m", {cuboid.center_m.x(), cuboid.center_m.y(), cuboid.center_m.z()}},
          {"size_m", {cuboid.size_m.x(), cuboid.size_m.y(), cuboid.size_m.z()}},
          {"yaw_rad", cuboid.yaw_rad}};
}

// Per truth box, the tallies of the tracks that matched it: decisions, uncertainty reasons, and (for the tracks
// that reached the map) the combination of reasons each track had, "certain" for none.
struct BoxTrackTally {
  std::map<std::string, int64_t> outcomes;
  std::map<std::string, int64_t> uncertainty;
  std::map<std::string, int64_t> uncertainty_combinations;
};
using TracksByBox = std::map<int32_t, BoxTrackTally>;

constexpr std::array<std::pair<uint32_t, const char*>, 5> kPositionIssueNames = {{
    {mapping::kPlaneTooFar, "plane_too_far"},
    {mapping::kTooFewInliers, "too_few_inliers"},
    {mapping::kNotFrontal, "not_frontal"},
    {mapping::kAtImageSide, "at_image_side"},
    {mapping::kObjectBehind, "object_behind"},
}};

// "added_certain", "added_uncertain", "merged" or "skipped_<reason>".
std::string TrackOutcomeName(const mapping::TrackResult& track) {
  switch (track.decision) {
    case mapping::TrackDecision::kAdded:
      return track.uncertain_in_detection || track.position_issues != 0 ? "added_uncertain" : "added_certain";
    case mapping::TrackDecision::kMerged:
      return "merged";
    case mapping::TrackDecision::kSkipped:
      break;
  }
  return absl::StrCat("skipped_", mapping::SkipReasonName(track.skip_reason));
}

// Counts one track's decision (or skip reason) in `outcomes` and its uncertainty reasons in `uncertainty`.
void TallyTrack(const mapping::TrackResult& track, std::map<std::string, int64_t>* outcomes,
                std::map<std::string, int64_t>* uncertainty) {
  ++(*outcomes)[TrackOutcomeName(track)];
  if (track.uncertain_in_detection) ++(*uncertainty)["uncertain_in_detection"];
  for (const auto& [bit, name] : kPositionIssueNames) {
    if (track.position_issues & bit) ++(*uncertainty)[name];
  }
}

// The names of a track's uncertainty reasons joined by '+', "certain" when it has none.
std::string UncertaintyCombination(const mapping::TrackResult& track) {
  std::vector<std::string> names;
  if (track.uncertain_in_detection) names.push_back("detection");
  for (const auto& [bit, name] : kPositionIssueNames) {
    if (track.position_issues & bit) names.push_back(name);
  }
  return names.empty() ? "certain" : absl::StrJoin(names, "+");
}

// The map at the end of the run and the truth, with the scorer's matching: per counted object the truth box
// it matched (index into "truth", -1 for none) or, for a double count, the truth box another object claimed.
absl::Status WriteMapDump(const std::string& path, const std::vector<mapping::MapObject>& objects,
                          const std::vector<const mapping::MapObject*>& certain_objects,
                          const scoring::MapScore& score, const sim::Warehouse& warehouse,
                          const std::set<int32_t>& seen_boxes, const TracksByBox& tracks_by_box) {
  nlohmann::json dump = {{"objects", nlohmann::json::array()}, {"truth", nlohmann::json::array()}};
  for (const mapping::MapObject& object : objects) {
    nlohmann::json entry = CuboidJson(object.cuboid);
    entry["id"] = object.id;
    entry["observations"] = object.observations;
    entry["tracks"] = object.tracks.size();
    for (const mapping::TrackKey& track : object.tracks) {
      entry["track_keys"].push_back(absl::StrCat(track.vehicle_id, ":", track.track_id));
    }
    entry["confidence"] = object.confidence;
    if (!object.points_world.empty()) {  // the extent of the merged points, world axes
      Eigen::Vector3f low = object.points_world.front();
      Eigen::Vector3f high = low;
      for (const Eigen::Vector3f& point : object.points_world) {
        low = low.cwiseMin(point);
        high = high.cwiseMax(point);
      }
      entry["points_min_m"] = {low.x(), low.y(), low.z()};
      entry["points_max_m"] = {high.x(), high.y(), high.z()};
    }
    for (size_t i = 0; i < certain_objects.size(); ++i) {
      if (certain_objects[i] != &object) continue;
      entry["truth"] = score.truth_of_counted[i];
      entry["double_count_of"] = score.claimed_truth_of_double_count[i];
    }
    dump["objects"].push_back(entry);
  }
  for (size_t i = 0; i < warehouse.boxes.size(); ++i) {
    nlohmann::json entry = CuboidJson(warehouse.boxes[i].cuboid);
    entry["id"] = warehouse.boxes[i].id;
    entry["seen"] = seen_boxes.count(warehouse.boxes[i].id) > 0;
    entry["matched"] = static_cast<bool>(score.matched[i]);
    if (const auto tracks = tracks_by_box.find(warehouse.boxes[i].id); tracks != tracks_by_box.end()) {
      entry["track_outcomes"] = tracks->second.outcomes;
      entry["track_uncertainty"] = tracks->second.uncertainty;
      entry["track_uncertainty_combinations"] = tracks->second.uncertainty_combinations;
    }
    dump["truth"].push_back(entry);
  }
  std::ofstream out(path);
  out << dump.dump() << "\n";
  if (!out) return absl::InvalidArgumentError(absl::StrCat("cannot write --map-out file ", path));
  return absl::OkStatus();
}

// The pipeline's options from the flags; INVALID_ARGUMENT naming the bad option.
absl::StatusOr<PipelineOptions> BuildPipelineOptions(const EvalConfig& config) {
  PipelineOptions options;
  options.map.tracking_threshold = config.tt;
  options.map.detection_threshold = config.td;
  if (config.tp == "low") {
    options.map.position = mapping::LowPositionThresholds();
  } else if (config.tp == "high") {
    options.map.position = mapping::HighPositionThresholds();
  } else {
    return absl::InvalidArgumentError("--tp must be high or low");
  }
  mapping::PositionThresholds& position = options.map.position;
  if (!std::isnan(config.max_plane_distance_m)) position.max_plane_distance_m = config.max_plane_distance_m;
  if (!std::isnan(config.min_inliers)) position.min_inliers = static_cast<int>(config.min_inliers);
  if (!std::isnan(config.min_inlier_fraction)) position.min_inlier_fraction = config.min_inlier_fraction;
  if (!std::isnan(config.max_view_angle_deg)) position.max_view_angle_deg = config.max_view_angle_deg;
  if (!std::isnan(config.image_side_margin_px)) position.image_side_margin_px = config.image_side_margin_px;
  if (!std::isnan(config.max_rising_behind_fraction)) {
    position.max_rising_behind_fraction = config.max_rising_behind_fraction;
  }
  if (!std::isnan(config.overlap_threshold)) options.map.overlap_threshold = config.overlap_threshold;
  if (!std::isnan(config.min_face_size_m)) options.map.min_face_size_m = config.min_face_size_m;
  if (!std::isnan(config.max_face_size_m)) options.map.max_face_size_m = config.max_face_size_m;
  if (!std::isnan(config.min_object_depth_m)) options.map.min_object_depth_m = config.min_object_depth_m;
  if (!std::isnan(config.opposite_faces)) options.map.merge_opposite_faces = config.opposite_faces != 0.0;
  if (!std::isnan(config.opposite_face_min_iou)) options.map.opposite_face_min_iou = config.opposite_face_min_iou;
  if (!std::isnan(config.opposite_partial)) options.map.opposite_face_partial_views = config.opposite_partial != 0.0;
  if (!std::isnan(config.top_slivers)) options.map.join_top_slivers = config.top_slivers != 0.0;
  if (!std::isnan(config.ignore_support)) options.map.inlier_fraction_ignores_support = config.ignore_support != 0.0;
  if (!std::isnan(config.sliver_max_height_fraction)) {
    options.map.sliver_max_height_fraction = config.sliver_max_height_fraction;
  }
  if (!std::isnan(config.plane_fit_attempts)) options.map.plane_fit_attempts = static_cast<int>(config.plane_fit_attempts);
  if (!std::isnan(config.min_points)) options.map.min_points = static_cast<int>(config.min_points);
  if (!std::isnan(config.sor_mean_k)) options.map.sor_mean_k = static_cast<int>(config.sor_mean_k);
  if (!std::isnan(config.sor_stddev_multiplier)) options.map.sor_stddev_multiplier = config.sor_stddev_multiplier;
  if (!std::isnan(config.filter_threads)) options.map.filter_threads = static_cast<int>(config.filter_threads);
  if (config.track_cloud == "returns") {
    options.track_cloud = TrackCloudSource::kVisibleReturns;
  } else if (config.track_cloud != "pixels") {
    return absl::InvalidArgumentError(
        absl::StrCat("--track-cloud must be pixels or returns, got '", config.track_cloud, "'"));
  }
  if (absl::Status valid = mapping::ValidateMapCreatorOptions(options.map); !valid.ok()) return valid;
  return options;
}

EvalFigures RunInventoryEval(const EvalConfig& config) {
  EvalFigures figures;
  absl::StatusOr<sim::WarehousePreset> preset = sim::ParseWarehousePreset(config.warehouse);
  if (!preset.ok()) {
    figures.error = std::string(preset.status().message());
    return figures;
  }
  sim::SimulatorOptions sim_options;
  sim_options.seed = config.seed;
  sim_options.warehouse = *preset;
  sim_options.num_agvs = config.agvs;
  sim_options.start_on_route = true;
  absl::StatusOr<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(sim_options);
  if (!simulator.ok()) {
    figures.error = std::string(simulator.status().message());
    return figures;
  }
  const sim::Warehouse& warehouse = (*simulator)->warehouse();

  absl::StatusOr<PipelineOptions> built = BuildPipelineOptions(config);
  if (!built.ok()) {
    figures.error = std::string(built.status().message());
    return figures;
  }
  const PipelineOptions options = *std::move(built);
  const mapping::PositionThresholds& position = options.map.position;
  std::unique_ptr<detection::BoxDetector> detector;
  std::optional<detection::OracleDetector> oracle;
  if (config.detector.rfind("oracle", 0) == 0) {
    absl::StatusOr<detection::OracleOptions> oracle_options = detection::ParseOracleSpec(config.detector);
    if (!oracle_options.ok()) {
      figures.error = std::string(oracle_options.status().message());
      return figures;
    }
    oracle_options->seed ^= config.seed;
    oracle.emplace(*oracle_options);
  } else {
    absl::StatusOr<detection::DetectorOptions> detector_options = detection::ParseDetectorSpec(config.detector);
    if (!detector_options.ok()) {
      figures.error = std::string(detector_options.status().message());
      return figures;
    }
    absl::StatusOr<std::unique_ptr<detection::BoxDetector>> created = detection::CreateDetector(*detector_options);
    if (!created.ok()) {
      figures.error = std::string(created.status().message());
      return figures;
    }
    detector = std::move(*created);
  }
  absl::StatusOr<std::unique_ptr<InventoryPipeline>> pipeline = InventoryPipeline::Create(options, std::move(detector));
  if (!pipeline.ok()) {
    figures.error = std::string(pipeline.status().message());
    return figures;
  }

  std::vector<std::unique_ptr<navigation::SimAgvNavigator>> navigators;
  if (config.nav == "explore") {
    navigation::SimNavigatorOptions navigator_options;
    navigator_options.dynamic_vehicles = navigation::DynamicVehicleSource::kDetector;
    for (const sim::RackRow& rack : warehouse.racks) navigator_options.rack_footprints.push_back(rack.footprint);
    const std::vector<std::string> agv_ids = (*simulator)->agv_ids();
    for (size_t i = 0; i < agv_ids.size(); ++i) {
      navigation::ExplorationPolicyOptions policy_options;
      policy_options.backend = config.policy;
      policy_options.seed = config.seed + i;
      absl::StatusOr<std::unique_ptr<navigation::SimAgvNavigator>> navigator =
          navigation::SimAgvNavigator::Create(agv_ids[i], policy_options, navigator_options);
      if (!navigator.ok()) {
        figures.error = std::string(navigator.status().message());
        return figures;
      }
      navigators.push_back(std::move(*navigator));
    }
  }

  const double route_s = RouteLengthM(warehouse.sweep_route) / sim_options.route.cruise_speed_mps * 1.15;
  const double duration_s = config.seconds > 0 ? config.seconds : route_s;
  std::set<int32_t> seen_boxes;
  detection::MatchResult alone;
  // Why tracks did or did not reach the map (decision or skip reason -> count), and why they were uncertain.
  std::map<std::string, int64_t> track_outcomes;
  std::map<std::string, int64_t> track_uncertainty;
  // The same per ground-truth box id, over the tracks whose 2D box best matches it (IoU >= kDetectorIou), with
  // the face's inlier count against min_inliers (for --map-out: why a seen box was not counted).
  TracksByBox tracks_by_box;
  std::ofstream tracks_out;
  if (!config.tracks_out_path.empty()) {
    tracks_out.open(config.tracks_out_path);
    if (!tracks_out) {
      figures.error = absl::StrCat("cannot write --tracks-out file ", config.tracks_out_path);
      return figures;
    }
    tracks_out << "frame,vehicle,track,truth_box,truth_top_m,outcome,uncertainty,inliers,face_candidates,"
                  "plane_distance_m,view_angle_deg,x_min,y_min,x_max,y_max,object_id\n";
  }
  int64_t frames = 0;
  double map_ms_total = 0;
  double detector_ms_total = 0;
  const auto wall_start = std::chrono::steady_clock::now();
  while ((*simulator)->time_s() < duration_s && (config.max_frames == 0 || frames < config.max_frames)) {
    for (const auto& navigator : navigators) {
      if (absl::StatusOr<int> action = navigator->Command(**simulator); !action.ok()) {
        figures.error = std::string(action.status().message());
        return figures;
      }
    }
    absl::StatusOr<std::vector<sim::SensorFrame>> step = (*simulator)->Step(kFramePeriodS);
    if (!step.ok()) {
      figures.error = std::string(step.status().message());
      return figures;
    }
    for (const sim::SensorFrame& frame : *step) {
      for (const auto& navigator : navigators) {
        if (absl::Status fed = navigator->Feed(frame); !fed.ok()) {
          figures.error = std::string(fed.message());
          return figures;
        }
      }
      if (!frame.has_image || !frame.has_lidar) continue;
      PipelineFrame input;
      input.vehicle_id = frame.vehicle_id;
      input.stamp_ns = static_cast<int64_t>(std::llround(frame.stamp_s * 1e9)) + 1;
      input.bgr = frame.image_bgr;
      input.cloud_vehicle = frame.lidar;
      input.world_from_vehicle = frame.localization_pose.ToRigid3();
      input.intrinsics = depth::PinholeIntrinsics{frame.camera.fx, frame.camera.fy, frame.camera.cx, frame.camera.cy,
                                                  frame.camera.width, frame.camera.height};
      input.vehicle_from_camera = frame.base_from_camera;
      std::vector<detection::Detection> truth_boxes;
      std::vector<int32_t> truth_box_ids;  // parallel to truth_boxes
      // Boxes in view but less than kVisibleForRecall visible: a detection of one is no false positive of
      // the detector alone, nor is missing it a miss (until 2026-12-25 such detections were false positives).
      std::vector<detection::Detection> partly_visible_boxes;
      std::vector<detection::TruthBox> oracle_input;
      for (const sim::VisibleBox& visible : frame.truth.visible_boxes) {
        const detection::Detection box{visible.x_min, visible.y_min, visible.x_max, visible.y_max, 1.0f, 0};
        oracle_input.push_back(detection::TruthBox{box, visible.visible_fraction});
        if (visible.visible_fraction >= kVisibleForRecall) {
          seen_boxes.insert(visible.box_id);
          truth_boxes.push_back(box);
          truth_box_ids.push_back(visible.box_id);
        } else {
          partly_visible_boxes.push_back(box);
        }
      }
      const auto detect_start = std::chrono::steady_clock::now();
      std::vector<detection::Detection> oracle_detections;
      if (oracle.has_value()) oracle_detections = oracle->Detect(oracle_input, frame.camera.width, frame.camera.height);
      absl::StatusOr<PipelineResult> result =
          (*pipeline)->Process(input, oracle.has_value() ? &oracle_detections : nullptr);
      if (!result.ok()) {
        figures.error = std::string(result.status().message());
        return figures;
      }
      detector_ms_total +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - detect_start).count() -
          result->map_ms;
      map_ms_total += result->map_ms;
      for (size_t t = 0; t < result->update.tracks.size(); ++t) {
        const mapping::TrackResult& track = result->update.tracks[t];
        TallyTrack(track, &track_outcomes, &track_uncertainty);
        if ((config.map_out_path.empty() && config.tracks_out_path.empty()) || t >= result->tracks.size()) continue;
        const tracking::Track& box = result->tracks[t];
        const detection::Detection track_box{box.x_min, box.y_min, box.x_max, box.y_max, box.score, 0};
        double best_iou = kDetectorIou;
        int best = -1;
        for (size_t b = 0; b < truth_boxes.size(); ++b) {
          const double iou = detection::BoxIou(track_box, truth_boxes[b]);
          if (iou >= best_iou) {
            best_iou = iou;
            best = static_cast<int>(b);
          }
        }
        if (tracks_out.is_open()) {
          const int32_t box_id = best >= 0 ? truth_box_ids[best] : -1;
          double box_top_m = std::nan("");
          for (const sim::BoxTruth& truth : warehouse.boxes) {
            if (truth.id == box_id) box_top_m = truth.cuboid.center_m.z() + truth.cuboid.size_m.z() / 2;
          }
          tracks_out << frames << "," << frame.vehicle_id << "," << track.track_id << "," << box_id << ","
                     << box_top_m << "," << TrackOutcomeName(track) << "," << UncertaintyCombination(track) << ","
                     << track.inliers << "," << track.face_candidates << "," << track.plane_distance_m << ","
                     << track.view_angle_deg << "," << box.x_min << ","
                     << box.y_min << "," << box.x_max << "," << box.y_max << "," << track.object_id << "\n";
        }
        if (best >= 0) {
          BoxTrackTally& tally = tracks_by_box[truth_box_ids[best]];
          TallyTrack(track, &tally.outcomes, &tally.uncertainty);
          ++tally.uncertainty[track.inliers < options.map.position.min_inliers ? "below_min_inliers"
                                                                                : "min_inliers_or_more"];
          if (track.decision != mapping::TrackDecision::kSkipped) {
            ++tally.uncertainty_combinations[UncertaintyCombination(track)];
          }
        }
      }
      const detection::MatchResult match = detection::MatchDetections(result->detections, truth_boxes, partly_visible_boxes, kDetectorIou);
      alone.true_positives += match.true_positives;
      alone.false_positives += match.false_positives;
      alone.false_negatives += match.false_negatives;
      ++frames;
    }
    if (!navigators.empty()) {
      std::vector<Cuboid> uncertain_areas;
      for (const mapping::MapObject& object : (*pipeline)->map().objects()) {
        if (object.id < 0) uncertain_areas.push_back(object.cuboid);
      }
      for (const auto& navigator : navigators) navigator->SetExploreAreas(uncertain_areas);
    }
  }
  if (frames == 0) {
    figures.error = "the simulation produced no camera + lidar frame";
    return figures;
  }

  // Score the map.
  std::vector<Cuboid> certain;
  std::vector<Cuboid> uncertain;
  for (const mapping::MapObject& object : (*pipeline)->map().objects()) {
    (object.certain() ? certain : uncertain).push_back(object.cuboid);
  }
  std::vector<Cuboid> truth;
  for (const sim::BoxTruth& box : warehouse.boxes) truth.push_back(box.cuboid);
  const scoring::MapScore score = scoring::ScoreMap(certain, uncertain, truth);
  // Each false positive: where it is, how it was built, and (double counts) the box already counted there.
  nlohmann::json false_positive_details = nlohmann::json::array();
  std::vector<const mapping::MapObject*> certain_objects;
  for (const mapping::MapObject& object : (*pipeline)->map().objects()) {
    if (object.certain()) certain_objects.push_back(&object);
  }
  for (size_t i = 0; i < certain_objects.size(); ++i) {
    if (score.truth_of_counted[i] >= 0) continue;
    const mapping::MapObject& object = *certain_objects[i];
    nlohmann::json detail = {{"id", object.id},
                             {"center_m", {object.cuboid.center_m.x(), object.cuboid.center_m.y(), object.cuboid.center_m.z()}},
                             {"size_m", {object.cuboid.size_m.x(), object.cuboid.size_m.y(), object.cuboid.size_m.z()}},
                             {"observations", object.observations},
                             {"tracks", object.tracks.size()}};
    const int claimed = score.claimed_truth_of_double_count[i];
    if (claimed >= 0) {
      const Cuboid& box = truth[static_cast<size_t>(claimed)];
      detail["double_count_of"] = {{"center_m", {box.center_m.x(), box.center_m.y(), box.center_m.z()}},
                                   {"size_m", {box.size_m.x(), box.size_m.y(), box.size_m.z()}}};
    }
    false_positive_details.push_back(detail);
  }
  int seen_and_counted = 0;
  for (size_t i = 0; i < warehouse.boxes.size(); ++i) {
    if (score.matched[i] && seen_boxes.count(warehouse.boxes[i].id)) ++seen_and_counted;
  }
  if (!config.map_out_path.empty()) {
    if (absl::Status written = WriteMapDump(config.map_out_path, (*pipeline)->map().objects(), certain_objects, score,
                                            warehouse, seen_boxes, tracks_by_box);
        !written.ok()) {
      figures.error = std::string(written.message());
      return figures;
    }
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  figures.json = {
      {"seed", config.seed},
      {"warehouse", config.warehouse},
      {"agvs", config.agvs},
      {"nav", config.nav},
      {"detector", config.detector},
      {"tt", config.tt},
      {"td", config.td},
      {"tp", config.tp},
      {"tp_thresholds",
       {{"max_plane_distance_m", position.max_plane_distance_m},
        {"min_inliers", position.min_inliers},
        {"min_inlier_fraction", position.min_inlier_fraction},
        {"max_view_angle_deg", position.max_view_angle_deg},
        {"image_side_margin_px", position.image_side_margin_px},
        {"max_rising_behind_fraction", position.max_rising_behind_fraction}}},
      {"overlap_threshold", options.map.overlap_threshold},
      {"frames", frames},
      {"simulated_seconds", (*simulator)->time_s()},
      {"ground_truth_boxes", warehouse.boxes.size()},
      {"boxes_seen", seen_boxes.size()},
      {"counted", score.counted},
      {"true_positives", score.true_positives},
      {"false_positives", score.false_positives},
      {"double_counts", score.double_counts},
      {"precision", OrNull(score.Precision())},
      {"recall", Ratio(seen_and_counted, seen_boxes.size())},
      {"uncertain_true", score.uncertain_true},
      {"uncertain_false", score.uncertain_false},
      {"detector_alone_precision", Ratio(alone.true_positives, alone.true_positives + alone.false_positives)},
      {"detector_alone_recall", Ratio(alone.true_positives, alone.true_positives + alone.false_negatives)},
      {"mean_position_error_m", OrNull(score.MeanPositionErrorM())},
      {"ms_per_frame_map", map_ms_total / frames},
      {"ms_per_frame_detector", detector_ms_total / frames},
      {"wall_seconds", wall_s},
      {"track_outcomes", track_outcomes},
      {"false_positive_details", false_positive_details},
      {"track_uncertainty", track_uncertainty},
  };
  figures.ok = true;
  return figures;
}

absl::StatusOr<EvalConfig> ReadConfig(const eval::EvalArgs& args) {
  EvalConfig config;
  const auto seed = args.GetSeed("seed", 101);
  const auto agvs = args.GetInt("agvs", 1);
  const auto tt = args.GetDouble("tt", 0.3);
  const auto td = args.GetDouble("td", 0.5);
  const auto seconds = args.GetDouble("seconds", 0);
  const auto frames = args.GetInt("frames", 0);
  for (const absl::Status& status : {seed.status(), agvs.status(), tt.status(), td.status(), seconds.status(),
                                     frames.status()}) {
    if (!status.ok()) return status;
  }
  config.seed = static_cast<uint64_t>(*seed);
  config.agvs = static_cast<int>(*agvs);
  config.tt = *tt;
  config.td = *td;
  config.seconds = *seconds;
  config.max_frames = *frames;
  config.warehouse = args.GetString("warehouse", "small");
  config.detector = args.GetString("detector", "oracle");
  config.tp = args.GetString("tp", "high");
  config.map_out_path = args.GetString("map-out", "");
  config.tracks_out_path = args.GetString("tracks-out", "");
  config.track_cloud = args.GetString("track-cloud", "pixels");
  const std::pair<const char*, double*> overrides[] = {{"max-plane-distance", &config.max_plane_distance_m},
                                                       {"min-inliers", &config.min_inliers},
                                                       {"min-inlier-fraction", &config.min_inlier_fraction},
                                                       {"max-view-angle", &config.max_view_angle_deg},
                                                       {"side-margin", &config.image_side_margin_px},
                                                       {"max-rising-behind", &config.max_rising_behind_fraction},
                                                       {"overlap-threshold", &config.overlap_threshold},
                                                       {"min-face-size", &config.min_face_size_m},
                                                       {"max-face-size", &config.max_face_size_m},
                                                       {"plane-fit-attempts", &config.plane_fit_attempts},
                                                       {"min-object-depth", &config.min_object_depth_m},
                                                       {"opposite-faces", &config.opposite_faces},
                                                       {"opposite-face-min-iou", &config.opposite_face_min_iou},
                                                       {"opposite-partial", &config.opposite_partial},
                                                       {"top-slivers", &config.top_slivers},
                                                       {"sliver-max-height-fraction", &config.sliver_max_height_fraction},
                                                       {"min-points", &config.min_points},
                                                       {"sor-mean-k", &config.sor_mean_k},
                                                       {"sor-stddev-multiplier", &config.sor_stddev_multiplier},
                                                       {"filter-threads", &config.filter_threads},
                                                       {"ignore-support", &config.ignore_support}};
  for (const auto& [flag, value] : overrides) {
    const absl::StatusOr<double> parsed = args.GetDouble(flag, std::nan(""));
    if (!parsed.ok()) return parsed.status();
    *value = *parsed;
  }
  config.nav = args.GetString("nav", "route");
  if (config.nav != "route" && config.nav != "explore") {
    return absl::InvalidArgumentError(absl::StrCat("--nav must be route or explore, got '", config.nav, "'"));
  }
  config.policy = args.GetString("policy", "rl");
  if (config.policy != "rl" && config.policy != "frontier" && config.policy != "random") {
    return absl::InvalidArgumentError(absl::StrCat("--policy must be rl, frontier or random, got '", config.policy, "'"));
  }
  if (config.agvs < 1 || config.agvs > 8) return absl::InvalidArgumentError("--agvs must be 1..8");
  if (absl::StatusOr<PipelineOptions> options = BuildPipelineOptions(config); !options.ok()) return options.status();
  return config;
}

void Emit(const nlohmann::json& json, bool as_json) { std::cout << (as_json ? json.dump() : json.dump(2)) << std::endl; }

int RunInventory(const eval::EvalArgs& args) {
  absl::StatusOr<EvalConfig> config = ReadConfig(args);
  const bool as_json = args.GetBool("json");
  absl::Status finish = args.Finish();
  if (!config.ok() || !finish.ok()) {
    std::cerr << "rackscan-eval inventory: " << (config.ok() ? finish.message() : config.status().message()) << "\n";
    return 2;
  }
  const EvalFigures figures = RunInventoryEval(*config);
  if (!figures.ok) {
    std::cerr << "rackscan-eval inventory: " << figures.error << "\n";
    return 1;
  }
  Emit(figures.json, as_json);
  return 0;
}

int RunTable1(const eval::EvalArgs& args) {
  absl::StatusOr<EvalConfig> base = ReadConfig(args);
  const bool as_json = args.GetBool("json");
  absl::Status finish = args.Finish();
  if (!base.ok() || !finish.ok()) {
    std::cerr << "rackscan-eval table1: " << (base.ok() ? finish.message() : base.status().message()) << "\n";
    return 2;
  }
  struct Row {
    double tt;
    double td;
    const char* tp;
  };
  const Row rows[] = {{0.3, 0.9, "high"}, {0.3, 0.5, "high"}, {0.0, 0.5, "high"},
                      {0.3, 0.9, "low"},  {0.3, 0.5, "low"},  {0.0, 0.5, "low"}};
  nlohmann::json table = nlohmann::json::array();
  std::string markdown = "| | Precision | Recall | Uncertain (T/F) |\n|---|---|---|---|\n";
  bool first = true;
  for (const Row& row : rows) {
    EvalConfig config = *base;
    config.tt = row.tt;
    config.td = row.td;
    config.tp = row.tp;
    const EvalFigures figures = RunInventoryEval(config);
    if (!figures.ok) {
      std::cerr << "rackscan-eval table1: " << figures.error << "\n";
      return 1;
    }
    if (first) {
      markdown += absl::StrCat("| Detector alone | ", Cell(figures.json["detector_alone_precision"]), " | ",
                               Cell(figures.json["detector_alone_recall"]), " | - |\n");
      table.push_back({{"row", "detector_alone"},
                       {"precision", figures.json["detector_alone_precision"]},
                       {"recall", figures.json["detector_alone_recall"]}});
      first = false;
    }
    const std::string name = absl::StrCat("Tt=", row.tt, ", Td=", row.td, ", Tp=", row.tp[0] == 'h' ? "H" : "L");
    markdown += absl::StrCat("| ", name, " | ", Cell(figures.json["precision"]), " | ",
                             Cell(figures.json["recall"]), " | ", figures.json["uncertain_true"].get<int>(),
                             "/", figures.json["uncertain_false"].get<int>(), " |\n");
    nlohmann::json entry = figures.json;
    entry["row"] = name;
    table.push_back(entry);
  }
  if (as_json) {
    std::cerr << markdown;
    std::cout << nlohmann::json{{"seed", base->seed}, {"rows", table}}.dump() << std::endl;
  } else {
    std::cout << markdown;
  }
  return 0;
}

RACKSCAN_EVAL_SUBCOMMAND("inventory", "the inventory pipeline on a simulated route, scored against ground truth",
                         RunInventory);
RACKSCAN_EVAL_SUBCOMMAND("table1", "the paper's Table 1 ablations (Tt, Td, Tp) on one simulated sequence", RunTable1);

}  // namespace
}  // namespace rackscan::inventory
