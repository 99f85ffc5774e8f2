#ifndef RACKSCAN_SERVICES_SIMULATOR_SIMULATOR_H_
#define RACKSCAN_SERVICES_SIMULATOR_SIMULATOR_H_

// The warehouse digital twin as an in-process library (no gRPC): a procedural warehouse (world.h), scripted
// traffic (vehicles.h), one or more AGVs driven by the kinematic bicycle model (common/kinematics), and
// their sensors: the front camera (camera/camera_renderer.h) and the two-lidar rig (lidar.h). Step() advances
// simulated time as fast as the CPU allows and returns the sensor frames that fell due.
//
// Frames (all right-handed, z up): world = "map"; base_link = the AGV's kinematic reference point on the
// floor, x forward; the camera frame is OpenCV's (x right, y down, z forward).
//
// Threading: not thread-safe; one thread drives a Simulator. Lifecycle: Create(), then any interleaving of
// Set*() and Step().

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/kinematics/bicycle_model.h"
#include "common/point_cloud.h"
#include "services/simulator/camera/camera_renderer.h"
#include "services/simulator/lidar.h"
#include "services/simulator/ray_caster.h"
#include "services/simulator/route_path.h"
#include "services/simulator/scene.h"
#include "services/simulator/vehicles.h"
#include "services/simulator/world.h"

namespace rackscan::sim {

// The AGV's body as a box in base_link, metres.
struct AgvBodyOptions {
  double length_m = 2.0;
  double width_m = 1.0;
  double height_m = 1.9;
  double center_x_m = 0.4;  // body centre ahead of the kinematic reference point
};

// The front camera. Position in base_link (metres), pitch in radians (positive looks down).
struct CameraMountOptions {
  double x_m = 1.45;
  double y_m = 0.0;
  double z_m = 1.6;
  double pitch_rad = 0.0;
  int width_px = 640;
  int height_px = 480;
  double horizontal_fov_deg = 90.0;
};

// The scripted aisle sweep controller (pure pursuit on the warehouse's sweep_route).
struct RouteFollowerOptions {
  double lookahead_m = 1.6;
  double cruise_speed_mps = kinematics::kFastSpeedMps;
  double turn_speed_mps = kinematics::kSlowSpeedMps;  // used while |steering| > turn_steering_rad
  double turn_steering_rad = 0.2;
  double safety_distance_m = 1.2;  // stops while a vehicle or AGV is this close ahead of the body
};

struct SimulatorOptions {
  uint64_t seed = 1;
  WarehousePreset warehouse = WarehousePreset::kSmall;
  // Overrides the preset's options when set.
  std::optional<WarehouseOptions> warehouse_options;
  int num_agvs = 1;  // ids "agv-1" .. "agv-N"
  double physics_step_s = 0.02;
  double camera_rate_hz = 10.0;  // 0 disables the camera
  double lidar_rate_hz = 10.0;   // 0 disables the lidar
  kinematics::BicycleModelParams kinematics;
  AgvBodyOptions body;
  CameraMountOptions camera;
  RenderOptions render;
  LidarRigOptions lidar = DefaultAgvLidarRig();
  RayCasterOptions ray_caster;
  TrafficOptions traffic;
  RouteFollowerOptions route;
  // Localization (reflector triangulation in the paper): Gaussian noise per frame, metres / radians.
  double localization_noise_xy_m = 0.02;
  double localization_noise_yaw_rad = 0.005;
  // Every AGV starts on the sweep route and follows it until it receives a drive command or action.
  bool start_on_route = true;
};

enum class CollisionTarget { kStatic, kBox, kVehicle, kAgv, kOutOfBounds };
std::string CollisionTargetName(CollisionTarget target);

// One refused move: the AGV would have overlapped something, so it stayed where it was and stopped.
struct CollisionEvent {
  double stamp_s = 0.0;
  std::string agv_id;
  CollisionTarget target = CollisionTarget::kStatic;
  int32_t object_id = -1;         // box / vehicle id, -1 for static structure
  int32_t primitive_index = -1;   // index into the static scene, -1 otherwise
  Pose2 pose;                     // where the AGV stopped
  double target_speed_mps = 0.0;  // the vehicle's or other AGV's speed then; 0 for boxes and structure
};

struct FrameGroundTruth {
  // Boxes visible in the image (from the renderer), with their location codes.
  std::vector<VisibleBox> visible_boxes;
  std::vector<std::string> visible_box_location_codes;
  // Every other moving vehicle and AGV at the frame stamp.
  std::vector<VehicleState> vehicles;
};

struct SensorFrame {
  std::string vehicle_id;
  int64_t sequence = 0;  // per vehicle, from 1
  double stamp_s = 0.0;  // simulated time
  Pose2 true_pose;          // world_from_base, exact
  Pose2 localization_pose;  // world_from_base with the localization noise
  double speed_mps = 0.0;
  double steering_rad = 0.0;
  bool blocked = false;  // the last move was refused by a collision

  bool has_image = false;
  cv::Mat image_bgr;             // CV_8UC3
  PinholeCamera camera;          // intrinsics, and world_from_camera at the TRUE pose
  Rigid3 base_from_camera = Rigid3::Identity();

  bool has_lidar = false;
  PointCloud lidar;  // "base_link"; rings; object_ids when LidarRigOptions::with_object_ids

  FrameGroundTruth truth;
};

// The state of one AGV.
struct AgvState {
  std::string id;
  int32_t object_id = 0;
  Pose2 pose;
  kinematics::DriveCommand command;  // the command applied in the last step (zero speed while blocked)
  bool following_route = false;
  bool blocked = false;
  int64_t collisions = 0;
  double odometry_m = 0.0;
};

class Simulator {
 public:
  static absl::StatusOr<std::unique_ptr<Simulator>> Create(const SimulatorOptions& options);

  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const SimulatorOptions& options() const { return options_; }
  const Warehouse& warehouse() const { return warehouse_; }
  std::vector<std::string> agv_ids() const;
  double time_s() const { return time_s_; }

  // Drives the AGV with a continuous command (held until changed) and stops its route following.
  // INVALID_ARGUMENT for a command outside the kinematic limits, NOT_FOUND for an unknown id.
  absl::Status SetDriveCommand(const std::string& agv_id, const kinematics::DriveCommand& command);
  // The same with one of the 15 discrete actions (common/kinematics/bicycle_model.h).
  absl::Status SetAction(const std::string& agv_id, int action_index);
  // Hands the AGV (back) to the scripted sweep route.
  absl::Status FollowRoute(const std::string& agv_id);
  // Teleports an AGV (tests, scenario setup); INVALID_ARGUMENT when the body would overlap something.
  absl::Status SetPose(const std::string& agv_id, const Pose2& pose);

  // Advances the world by duration_s (> 0, rounded to whole physics steps) and returns the sensor frames
  // that fell due, in time order (one frame per AGV per sensor instant, holding every sensor due then).
  // With capture = false the sensor instants pass without rendering (fast-forward) and nothing is returned.
  absl::StatusOr<std::vector<SensorFrame>> Step(double duration_s, bool capture = true);
  // Captures a frame with every enabled sensor now, outside the schedule.
  absl::StatusOr<SensorFrame> CaptureFrame(const std::string& agv_id);

  absl::StatusOr<AgvState> agv_state(const std::string& agv_id) const;
  const std::vector<CollisionEvent>& collisions() const { return collisions_; }
  // Every moving thing now: scripted vehicles and AGVs.
  std::vector<VehicleState> VehicleStates() const;
  // The full scene at this instant as seen by `viewer_agv_id` (its own body left out; "" = everything).
  Scene SceneFor(const std::string& viewer_agv_id) const;
  // The camera of an AGV at its true pose now.
  absl::StatusOr<PinholeCamera> CameraFor(const std::string& agv_id) const;
  Rigid3 BaseFromCamera() const;

  // CPU seconds of the calling thread spent so far rendering the camera and ray casting the lidar (one
  // core; unaffected by other processes competing for the CPU), and the same in wall-clock seconds.
  double camera_cpu_seconds() const { return camera_cpu_seconds_; }
  double lidar_cpu_seconds() const { return lidar_cpu_seconds_; }
  double sensor_cpu_seconds() const { return camera_cpu_seconds_ + lidar_cpu_seconds_; }
  double sensor_wall_seconds() const { return sensor_wall_seconds_; }

 private:
  struct Agv {
    AgvState state;
    kinematics::DriveCommand command;
    double route_s_m = 0.0;
    int64_t sequence = 0;
  };
  explicit Simulator(const SimulatorOptions& options, Warehouse warehouse, SceneRayCaster caster, Traffic traffic,
                     kinematics::BicycleModel model, LidarRig lidar, RoutePath route);

  absl::StatusOr<Agv*> FindAgv(const std::string& agv_id);
  absl::StatusOr<const Agv*> FindAgv(const std::string& agv_id) const;
  Footprint BodyFootprint(const Pose2& pose) const;
  // The first thing the body would overlap at `pose`, or nullopt.
  std::optional<CollisionEvent> FindCollision(const Agv& agv, const Pose2& pose) const;
  kinematics::DriveCommand RouteCommand(Agv* agv) const;
  void PhysicsStep();
  absl::StatusOr<SensorFrame> MakeFrame(Agv* agv, bool with_camera, bool with_lidar);
  void AppendAgvPrimitives(const Agv& agv, std::vector<ScenePrimitive>* out) const;

  SimulatorOptions options_;
  Warehouse warehouse_;
  SceneRayCaster caster_;
  Traffic traffic_;
  kinematics::BicycleModel model_;
  LidarRig lidar_;
  RoutePath route_;
  CameraRenderer renderer_;
  std::vector<Agv> agvs_;
  // Static primitives that can block the AGV body (height overlap), with their footprints.
  std::vector<std::pair<int32_t, Footprint>> obstacles_;
  std::vector<CollisionEvent> collisions_;
  double time_s_ = 0.0;
  int64_t step_index_ = 0;
  int64_t next_camera_step_ = 0;
  int64_t next_lidar_step_ = 0;
  double camera_cpu_seconds_ = 0.0;
  double lidar_cpu_seconds_ = 0.0;
  double sensor_wall_seconds_ = 0.0;
};

// JSON for one frame's ground truth: stamp, poses, camera intrinsics/extrinsics, lidar extrinsics, visible
// boxes (id, location code, 2D box in pixels, visible fraction) and every vehicle's pose and velocity.
nlohmann::json FrameGroundTruthToJson(const SensorFrame& frame, const SimulatorOptions& options);
nlohmann::json VehicleStateToJson(const VehicleState& state);
nlohmann::json Pose2ToJson(const Pose2& pose);

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_SIMULATOR_H_
