// rackscan-eval sim: steps the digital twin in-process, optionally dumps every frame, and prints the
// simulator's figures (docs/EVAL.md).
//
//   rackscan-eval sim --seed 1 --frames 50 --warehouse medium [--agvs 1] [--start-s 0] [--dump DIR] [--json]
//
// --start-s drives the sweep that many simulated seconds before the first recorded frame. frames_per_second
// is frames / (CPU seconds of camera render + lidar ray cast) on the one simulation thread;
// frames_per_second_wall is the same over wall-clock time (lower when other processes share the CPU).
//
// Dump layout (DIR):
//   layout.json                    the WMS layout (racks, aisles, locations with codes and cuboids)
//   ground_truth.json              every box (id, location code, cuboid) and, per frame stamp, every
//                                  vehicle's and AGV's pose and velocity
//   frames/<agv>_<seq>.png         the camera image (8-bit BGR written as PNG)
//   frames/<agv>_<seq>.bin         the merged lidar cloud in base_link: float32 little-endian x, y, z, intensity
//   frames/<agv>_<seq>.json        the frame's ground truth (FrameGroundTruthToJson)

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "services/simulator/simulator.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::sim {
namespace {

constexpr int64_t kMaxFrames = 100000;
constexpr int64_t kMaxAgvs = 16;
constexpr double kMaxStartS = 36000.0;

absl::Status WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  return absl::OkStatus();
}

absl::Status WriteCloudBin(const std::filesystem::path& path, const PointCloud& cloud) {
  static_assert(sizeof(float) == 4, "float32 expected");
  const uint32_t probe = 1;
  if (*reinterpret_cast<const uint8_t*>(&probe) != 1) {
    return absl::UnimplementedError("the .bin writer assumes a little-endian host");
  }
  std::ofstream out(path, std::ios::binary);
  for (const CloudPoint& p : cloud.points) {
    const float values[4] = {p.x, p.y, p.z, p.intensity};
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
  }
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  return absl::OkStatus();
}

int Fail(const std::string& message) {
  std::cerr << "rackscan-eval sim: " << message << "\n";
  return 1;
}

int RunSimEval(const eval::EvalArgs& args) {
  auto seed = args.GetSeed("seed", 1);
  auto frames_wanted = args.GetInt("frames", 20);
  auto agvs = args.GetInt("agvs", 1);
  const std::string dump = args.GetString("dump", "");
  const std::string warehouse_name = args.GetString("warehouse", "small");
  auto start_s = args.GetDouble("start-s", 0.0);
  const bool json = args.GetBool("json");
  for (const absl::Status& s : {seed.status(), frames_wanted.status(), agvs.status(), start_s.status()}) {
    if (!s.ok()) return Fail(std::string(s.message()));
  }
  if (absl::Status s = args.Finish(); !s.ok()) return Fail(std::string(s.message()));
  if (*frames_wanted < 1 || *frames_wanted > kMaxFrames) return Fail(absl::StrCat("--frames must be in [1, ", kMaxFrames, "]"));
  if (!(*start_s >= 0.0 && *start_s <= kMaxStartS)) return Fail(absl::StrCat("--start-s must be in [0, ", kMaxStartS, "]"));
  if (*agvs < 1 || *agvs > kMaxAgvs) return Fail(absl::StrCat("--agvs must be in [1, ", kMaxAgvs, "]"));
  auto preset = ParseWarehousePreset(warehouse_name);
  if (!preset.ok()) return Fail(std::string(preset.status().message()));
  // "One core": keep OpenCV from spreading the renderer's filters over threads.
  cv::setNumThreads(1);

  SimulatorOptions options;
  options.seed = static_cast<uint64_t>(*seed);
  options.warehouse = *preset;
  options.num_agvs = static_cast<int>(*agvs);
  auto sim = Simulator::Create(options);
  if (!sim.ok()) return Fail(std::string(sim.status().message()));
  const Warehouse& warehouse = (*sim)->warehouse();
  std::cerr << "sim: seed " << *seed << ", warehouse " << warehouse_name << ", " << warehouse.boxes.size()
            << " boxes, " << warehouse.static_scene.primitives.size() << " static primitives, "
            << warehouse.vehicles.size() << " scripted vehicles\n";

  if (*start_s > 0.0) {
    // Drive without sensors first (e.g. into the aisles).
    auto forward = (*sim)->Step(*start_s, /*capture=*/false);
    if (!forward.ok()) return Fail(std::string(forward.status().message()));
  }
  std::filesystem::path frames_dir;
  if (!dump.empty()) {
    frames_dir = std::filesystem::path(dump) / "frames";
    std::error_code error;
    std::filesystem::create_directories(frames_dir, error);
    if (error) return Fail(absl::StrCat("cannot create ", frames_dir.string(), ": ", error.message()));
    if (absl::Status s = WriteText(std::filesystem::path(dump) / "layout.json", LayoutToJson(warehouse).dump(1));
        !s.ok()) {
      return Fail(std::string(s.message()));
    }
  }

  nlohmann::json vehicle_track = nlohmann::json::array();
  int64_t frames = 0;        // of agv-1: the run lasts until it has `frames_wanted`
  int64_t total_frames = 0;  // of every AGV, each scored and dumped
  int64_t points = 0;
  int64_t visible = 0;
  double visible_fraction_sum = 0.0;
  const double frame_period_s = 1.0 / options.camera_rate_hz;
  while (frames < *frames_wanted) {
    auto step = (*sim)->Step(frame_period_s);
    if (!step.ok()) return Fail(std::string(step.status().message()));
    bool stamped = false;
    // Every AGV's frame of the step counts, also those after agv-1's last (until 2026-12-25 they were left out
    // but counted in `frames`; found in review).
    for (const SensorFrame& frame : *step) {
      if (frame.vehicle_id == "agv-1") ++frames;
      ++total_frames;
      points += static_cast<int64_t>(frame.lidar.size());
      visible += static_cast<int64_t>(frame.truth.visible_boxes.size());
      for (const VisibleBox& b : frame.truth.visible_boxes) visible_fraction_sum += b.visible_fraction;
      if (!stamped) {
        nlohmann::json states = nlohmann::json::array();
        for (const VehicleState& v : (*sim)->VehicleStates()) states.push_back(VehicleStateToJson(v));
        vehicle_track.push_back({{"stamp_s", frame.stamp_s}, {"vehicles", states}});
        stamped = true;
      }
      if (!dump.empty()) {
        const std::string stem = absl::StrFormat("%s_%06d", frame.vehicle_id, frame.sequence);
        if (frame.has_image && !cv::imwrite((frames_dir / (stem + ".png")).string(), frame.image_bgr)) {
          return Fail(absl::StrCat("cannot write ", stem, ".png"));
        }
        if (frame.has_lidar) {
          if (absl::Status s = WriteCloudBin(frames_dir / (stem + ".bin"), frame.lidar); !s.ok()) {
            return Fail(std::string(s.message()));
          }
        }
        if (absl::Status s = WriteText(frames_dir / (stem + ".json"), FrameGroundTruthToJson(frame, options).dump(1));
            !s.ok()) {
          return Fail(std::string(s.message()));
        }
      }
    }
  }
  if (!dump.empty()) {
    nlohmann::json truth = GroundTruthToJson(warehouse);
    truth["vehicle_states"] = vehicle_track;
    nlohmann::json collisions = nlohmann::json::array();
    for (const CollisionEvent& c : (*sim)->collisions()) {
      collisions.push_back({{"stamp_s", c.stamp_s}, {"agv_id", c.agv_id}, {"target", CollisionTargetName(c.target)},
                            {"object_id", c.object_id}, {"pose", Pose2ToJson(c.pose)}});
    }
    truth["collisions"] = collisions;
    if (absl::Status s = WriteText(std::filesystem::path(dump) / "ground_truth.json", truth.dump(1)); !s.ok()) {
      return Fail(std::string(s.message()));
    }
  }
  nlohmann::json odometry = nlohmann::json::object();
  for (const std::string& id : (*sim)->agv_ids()) odometry[id] = (*sim)->agv_state(id)->odometry_m;
  const double sensor_s = (*sim)->sensor_cpu_seconds();
  if (sensor_s <= 0.0) return Fail("no sensor time was measured");
  nlohmann::json result = {
      {"seed", *seed},
      {"warehouse", warehouse_name},
      {"agvs", options.num_agvs},
      {"frames", total_frames},
      {"points_per_frame", static_cast<double>(points) / total_frames},
      {"boxes_in_world", warehouse.boxes.size()},
      {"boxes_visible_mean", static_cast<double>(visible) / total_frames},
      {"visible_fraction_mean", visible > 0 ? visible_fraction_sum / visible : 0.0},
      {"frames_per_second", total_frames / sensor_s},
      {"frames_per_second_wall", total_frames / (*sim)->sensor_wall_seconds()},
      {"camera_ms_per_frame", 1000.0 * (*sim)->camera_cpu_seconds() / total_frames},
      {"lidar_ms_per_frame", 1000.0 * (*sim)->lidar_cpu_seconds() / total_frames},
      {"simulated_s", (*sim)->time_s()},
      {"collisions", (*sim)->collisions().size()},
      {"agv_odometry_m", odometry},
      {"dump", dump}};
  if (json) {
    std::cout << result.dump() << std::endl;
  } else {
    std::cout << result.dump(2) << std::endl;
  }
  return 0;
}

}  // namespace

RACKSCAN_EVAL_SUBCOMMAND("sim", "steps the warehouse digital twin, dumps frames, prints simulator figures",
                         RunSimEval);

}  // namespace rackscan::sim
