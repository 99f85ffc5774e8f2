#include "services/navigation/navigation_service.h"

#include <cmath>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "common/client_channel.h"
#include "common/cloud_codec.h"
#include "common/logging.h"
#include "common/proto_geometry.h"
#include "common/server_bootstrap.h"
#include "common/status_conversion.h"
#include "common/vehicle_id.h"
#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/vehicle_detection.grpc.pb.h"
#include "services/sensing/frame_validator.h"

namespace rackscan::navigation {
namespace {

constexpr double kDefaultControlRateHz = 10.0;
constexpr double kMaxControlRateHz = 100.0;
// Most vehicles one navigation service drives; each has a controller and a thread following its moving
// vehicles, so the fleet is bounded rather than grown by any id a client sends.
constexpr uint32_t kDefaultMaxVehicles = 64;
constexpr uint32_t kMaxMaxVehicles = 4096;
constexpr double kDefaultForgetSilentVehicleAfterS = 60.0;
constexpr double kMaxForgetSilentVehicleAfterS = 86400.0;
// A line that could come once per frame goes out for the first event and then every this many.
constexpr uint64_t kPerFrameLinesEvery = 100;

Mode ModeFromProto(v1::NavigationMode mode) {
  switch (mode) {
    case v1::NAVIGATION_MODE_MANUAL: return Mode::kManual;
    case v1::NAVIGATION_MODE_EXPLORE: return Mode::kExplore;
    case v1::NAVIGATION_MODE_STOPPED: return Mode::kStopped;
    default: return Mode::kIdle;
  }
}

v1::NavigationMode ModeToProto(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return v1::NAVIGATION_MODE_IDLE;
    case Mode::kManual: return v1::NAVIGATION_MODE_MANUAL;
    case Mode::kExplore: return v1::NAVIGATION_MODE_EXPLORE;
    case Mode::kStopped: return v1::NAVIGATION_MODE_STOPPED;
  }
  return v1::NAVIGATION_MODE_UNSPECIFIED;
}

v1::DriveCommand CommandToProto(const ControlOutput& output, int64_t stamp_ns) {
  v1::DriveCommand command;
  command.set_action(output.action);
  command.set_speed_mps(output.speed_mps);
  command.set_steering_rad(output.steering_rad);
  command.set_stamp_ns(stamp_ns);
  return command;
}

int64_t WallNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

absl::StatusOr<v1::NavigationOptions> ResolveNavigationOptions(v1::NavigationOptions options) {
  *options.mutable_server() = WithServerDefaults(options.server());
  if (absl::Status status = ValidateServerOptions(options.server(), "server"); !status.ok()) return status;
  for (const auto& [field, address] :
       {std::pair<const char*, const std::string&>{"sensing_address", options.sensing_address()},
        {"vehicle_detection_address", options.vehicle_detection_address()},
        {"inventory_mapping_address", options.inventory_mapping_address()}}) {
    if (!address.empty() && !IsHostPort(address)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": '", address, "' must be host:port or empty"));
    }
  }
  if (options.control_rate_hz() == 0) options.set_control_rate_hz(kDefaultControlRateHz);
  if (!(options.control_rate_hz() > 0 && options.control_rate_hz() <= kMaxControlRateHz)) {
    return absl::InvalidArgumentError(absl::StrCat("control_rate_hz: must be in (0, ", kMaxControlRateHz, "] Hz"));
  }
  if (options.policy().empty()) options.set_policy("rl");
  if (options.policy() != "rl" && options.policy() != "frontier" && options.policy() != "random") {
    return absl::InvalidArgumentError(
        absl::StrCat("policy: '", options.policy(), "' is not one of rl, frontier, random"));
  }
  if (options.obstacles().empty()) options.set_obstacles("remembered");
  if (options.obstacles() != "remembered" && options.obstacles() != "latest_scan") {
    return absl::InvalidArgumentError(
        absl::StrCat("obstacles: '", options.obstacles(), "' is not one of remembered, latest_scan"));
  }
  if (options.seed() == 0) options.set_seed(1);
  if (options.max_vehicles() == 0) options.set_max_vehicles(kDefaultMaxVehicles);
  if (options.max_vehicles() > kMaxMaxVehicles) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_vehicles: ", options.max_vehicles(), " is over the limit of ", kMaxMaxVehicles));
  }
  if (options.forget_silent_vehicle_after_s() == 0) {
    options.set_forget_silent_vehicle_after_s(kDefaultForgetSilentVehicleAfterS);
  }
  if (!(options.forget_silent_vehicle_after_s() > 0 &&
        options.forget_silent_vehicle_after_s() <= kMaxForgetSilentVehicleAfterS)) {
    return absl::InvalidArgumentError(absl::StrCat("forget_silent_vehicle_after_s: must be in (0, ",
                                                   kMaxForgetSilentVehicleAfterS, "] s"));
  }
  if (options.stop_margin_m() == 0) options.set_stop_margin_m(SafetyOptions().stop_margin_m);
  if (options.reaction_time_s() == 0) options.set_reaction_time_s(SafetyOptions().reaction_time_s);
  if (options.deceleration_mps2() == 0) options.set_deceleration_mps2(SafetyOptions().deceleration_mps2);
  if (!(options.stop_margin_m() > 0) || !(options.reaction_time_s() >= 0) || !(options.deceleration_mps2() > 0)) {
    return absl::InvalidArgumentError(
        "stop_margin_m and deceleration_mps2 must be positive and reaction_time_s non-negative");
  }
  return options;
}

absl::StatusOr<std::unique_ptr<NavigationService>> NavigationService::Create(const v1::NavigationOptions& options) {
  absl::StatusOr<kinematics::BicycleModel> model = kinematics::BicycleModel::Create(kinematics::BicycleModelParams());
  if (!model.ok()) return model.status();
  if (absl::Status valid = ValidateVehicleControllerOptions(VehicleControllerOptions()); !valid.ok()) return valid;
  // Fails early (bad policy file) rather than at the first vehicle.
  ExplorationPolicyOptions policy_options;
  policy_options.backend = options.policy();
  policy_options.policy_path = options.policy_path();
  policy_options.seed = options.seed();
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> probe = CreateExplorationPolicy(policy_options);
  if (!probe.ok()) return probe.status();
  spdlog::info("exploration policy: {}", (*probe)->Name());
  return std::unique_ptr<NavigationService>(new NavigationService(options, *model));
}

NavigationService::NavigationService(v1::NavigationOptions options, kinematics::BicycleModel model)
    : options_(std::move(options)),
      model_(model),
      planner_(MovePlannerOptions{1.0 / options_.control_rate_hz()}, model_),
      safety_([this] {
        SafetyOptions safety;
        safety.stop_margin_m = options_.stop_margin_m();
        safety.reaction_time_s = options_.reaction_time_s();
        safety.deceleration_mps2 = options_.deceleration_mps2();
        return safety;
      }(), model_),
      start_(std::chrono::steady_clock::now()) {}

NavigationService::~NavigationService() { Shutdown(); }

VehicleControllerOptions NavigationService::ControllerOptions() const {
  VehicleControllerOptions controller;
  controller.remember_obstacles = options_.obstacles() != "latest_scan";
  return controller;
}

double NavigationService::NowS() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

absl::StatusOr<std::shared_ptr<VehicleController>> NavigationService::Controller(const std::string& vehicle_id,
                                                                                 bool create) {
  if (!IsValidVehicleId(vehicle_id)) return absl::InvalidArgumentError(InvalidVehicleIdMessage(vehicle_id));
  // Room for one more vehicle, or why there is none; caller holds mutex_.
  const auto make_room = [this, &vehicle_id]() -> absl::Status {
    if (vehicles_.size() < options_.max_vehicles()) return absl::OkStatus();
    auto silent = vehicles_.end();
    for (auto it = vehicles_.begin(); it != vehicles_.end(); ++it) {
      if (it->second.command_streams > 0) continue;
      if (silent == vehicles_.end() || it->second.last_heard_s < silent->second.last_heard_s) silent = it;
    }
    if (silent == vehicles_.end() ||
        NowS() - silent->second.last_heard_s < options_.forget_silent_vehicle_after_s()) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "navigation already drives ", options_.max_vehicles(), " vehicles (max_vehicles), none silent for ",
          options_.forget_silent_vehicle_after_s(), " s (forget_silent_vehicle_after_s); vehicle '", vehicle_id,
          "' cannot be added"));
    }
    spdlog::warn("{}: forgotten after {:.0f} s without a sensing frame or command stream, to make room for {}",
                 silent->first, NowS() - silent->second.last_heard_s, vehicle_id);
    vehicles_.erase(silent);
    return absl::OkStatus();
  };
  ExplorationPolicyOptions policy_options;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = vehicles_.find(vehicle_id);
    if (it != vehicles_.end()) return it->second.controller;
    if (!create) {
      return absl::NotFoundError(absl::StrCat("navigation knows no vehicle '", vehicle_id,
                                              "': it has sent no sensing frame and opened no command stream"));
    }
    if (absl::Status room = make_room(); !room.ok()) return room;
    policy_options.seed = options_.seed() + policies_created_++;
  }
  // The policy is loaded (a weights file read) without the lock, so the other vehicles' control cycles go on.
  policy_options.backend = options_.policy();
  policy_options.policy_path = options_.policy_path();
  absl::StatusOr<std::unique_ptr<ExplorationPolicy>> policy = CreateExplorationPolicy(policy_options);
  if (!policy.ok()) return policy.status();
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  if (it != vehicles_.end()) return it->second.controller;  // another call created it meanwhile
  if (absl::Status room = make_room(); !room.ok()) return room;  // others may have been added meanwhile
  auto controller = std::make_shared<VehicleController>(vehicle_id, ControllerOptions(), &planner_, &safety_,
                                                        std::move(*policy));
  controller->UpdateExploreAreas(explore_areas_);  // inventory mapping sends areas only when they change
  vehicles_[vehicle_id] = VehicleEntry{controller, NowS(), 0};
  return controller;
}

void NavigationService::HeardFromLocked(const std::string& vehicle_id) {
  auto it = vehicles_.find(vehicle_id);
  if (it != vehicles_.end()) it->second.last_heard_s = NowS();
}

void NavigationService::Start() {
  control_thread_ = std::thread([this] { ControlLoop(); });
  if (options_.sensing_address().empty()) {
    spdlog::warn("no sensing_address: no pose or scan comes in, so no vehicle moves");
  } else {
    FrameSubscriber::Options subscriber;
    subscriber.address = options_.sensing_address();
    subscriber.channels = {v1::CHANNEL_POSE, v1::CHANNEL_CLOUD};
    subscriber.queue_frames = 2;  // only the newest matters for control
    sensing_ = std::make_unique<FrameSubscriber>(subscriber,
                                                 [this](const v1::Frame& frame, uint64_t) { OnSensingFrame(frame); });
    sensing_->Start();
  }
  if (!options_.inventory_mapping_address().empty()) {
    input_threads_.emplace_back([this, address = options_.inventory_mapping_address()] {
      auto stub = v1::InventoryMappingService::NewStub(CreateClientChannel(address, {.keepalive = true}));
      Backoff backoff{ReconnectOptions()};
      while (!stopping_) {
        grpc::ClientContext context;
        const ContextRegistration registration(this, &context);
        auto reader = stub->StreamUncertainAreas(&context, v1::StreamUncertainAreasRequest());
        v1::StreamUncertainAreasResponse response;
        while (!stopping_ && reader->Read(&response)) {
          backoff.Reset();
          std::vector<Cuboid> areas;
          for (const v1::UncertainArea& area : response.areas()) {
            absl::StatusOr<Cuboid> cuboid = FromProto(area.cuboid());
            if (cuboid.ok()) areas.push_back(*cuboid);
          }
          std::lock_guard<std::mutex> lock(mutex_);
          for (auto& [id, entry] : vehicles_) entry.controller->UpdateExploreAreas(areas);
          explore_areas_ = std::move(areas);
        }
        (void)reader->Finish();
        SleepUnlessStopping(backoff.Next());
      }
    });
  }
  if (!options_.vehicle_detection_address().empty()) {
    // One stream per vehicle, each followed by its own thread for as long as the service runs, so every
    // vehicle's list of moving vehicles stays as fresh as vehicle detection makes it. This thread starts a
    // follower for each vehicle navigation learns of.
    input_threads_.emplace_back([this, address = options_.vehicle_detection_address()] {
      const std::shared_ptr<grpc::Channel> channel = CreateClientChannel(address, {.keepalive = true});
      while (!stopping_) {
        std::vector<std::string> ids;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const auto& [id, entry] : vehicles_) ids.push_back(id);
        }
        {
          std::lock_guard<std::mutex> lock(followers_mutex_);
          const std::set<std::string> known(ids.begin(), ids.end());
          for (auto it = vehicle_followers_.begin(); it != vehicle_followers_.end();) {
            Follower& follower = *it->second;
            // A forgotten vehicle's follower ends (its call is cancelled) and is joined, so that vehicles that
            // come and go do not leave a thread and a stream each (found in review).
            if (known.count(it->first) == 0 && follower.open_call != nullptr) follower.open_call->TryCancel();
            if (follower.done) {
              follower.thread.join();
              it = vehicle_followers_.erase(it);
            } else {
              ++it;
            }
          }
          for (const std::string& id : ids) {
            if (stopping_ || vehicle_followers_.count(id)) continue;
            auto follower = std::make_unique<Follower>();
            Follower* self = follower.get();
            follower->thread = std::thread([this, id, channel, self] { FollowDynamicVehicles(id, channel, self); });
            vehicle_followers_.emplace(id, std::move(follower));
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
    });
  }
}

void NavigationService::FollowDynamicVehicles(const std::string& vehicle_id,
                                              const std::shared_ptr<grpc::Channel>& channel, Follower* self) {
  auto stub = v1::VehicleDetectionService::NewStub(channel);
  Backoff backoff{ReconnectOptions()};
  while (!stopping_) {
    grpc::ClientContext context;
    const ContextRegistration registration(this, &context);
    {
      std::lock_guard<std::mutex> lock(followers_mutex_);
      self->open_call = &context;
    }
    v1::StreamDynamicVehiclesRequest request;
    request.set_vehicle_id(vehicle_id);
    auto reader = stub->StreamDynamicVehicles(&context, request);
    v1::StreamDynamicVehiclesResponse response;
    while (!stopping_ && reader->Read(&response)) {
      backoff.Reset();
      std::vector<DynamicVehicleEstimate> vehicles;
      for (const v1::DynamicVehicle& vehicle : response.vehicles()) {
        absl::StatusOr<DynamicVehicleEstimate> estimate = MakeDynamicVehicleEstimate(
            Eigen::Vector2d(vehicle.pose().x_m(), vehicle.pose().y_m()),
            Eigen::Vector2d(vehicle.velocity_mps().x(), vehicle.velocity_mps().y()), vehicle.length_m(),
            vehicle.width_m());
        if (!estimate.ok()) {
          spdlog::warn("{}: vehicle detection reported track {}: {}; it is left out", vehicle_id, vehicle.track_id(),
                       std::string(estimate.status().message()));
          continue;
        }
        vehicles.push_back(*estimate);
      }
      absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(vehicle_id, false);
      if (controller.ok()) (*controller)->UpdateDynamicVehicles(vehicles, NowS());
    }
    const grpc::Status finished = reader->Finish();
    {
      std::lock_guard<std::mutex> lock(followers_mutex_);
      self->open_call = nullptr;
    }
    if (stopping_) break;
    if (absl::IsNotFound(Controller(vehicle_id, false).status())) break;  // forgotten: the spawner joins this
    // The controller drops a list that gets no fresh report (VehicleControllerOptions::vehicle_report_timeout_s).
    spdlog::warn("{}: vehicle detection stream ended ({}); moving vehicles are unknown until it is back",
                 vehicle_id, finished.error_message());
    SleepUnlessStopping(backoff.Next());
  }
  self->done = true;
}

void NavigationService::OnSensingFrame(const v1::Frame& frame) {
  if (!frame.has_pose() || !frame.has_cloud()) return;
  absl::StatusOr<Rigid3> pose = FromProto(frame.pose().pose());
  absl::StatusOr<PointCloud> cloud = DecodeCloud(frame.cloud());
  if (!pose.ok() || !cloud.ok()) return;
  absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(frame.vehicle_id(), true);
  if (!controller.ok()) {
    static EveryNthEvent refused(kPerFrameLinesEvery);
    if (uint64_t n = 0; refused.Count(&n)) {
      spdlog::warn("frame of {} not used ({} such frames): {}", frame.vehicle_id(), n, controller.status().ToString());
    }
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    HeardFromLocked(frame.vehicle_id());
  }
  std::vector<Eigen::Vector3f> obstacles = ThinObstaclePoints(*cloud, ObstacleOptionsFor(ControllerOptions()));
  (*controller)->UpdateSensing(ToPose2(*pose), std::move(obstacles), (*controller)->last_output().speed_mps, NowS());
}

void NavigationService::ControlLoop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / options_.control_rate_hz()));
  auto next = std::chrono::steady_clock::now();
  while (!stopping_) {
    next += period;
    const double now_s = NowS();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [id, entry] : vehicles_) entry.controller->Tick(now_s);
      ++tick_;
    }
    ticked_.notify_all();
    std::this_thread::sleep_until(next);
  }
}

grpc::Status NavigationService::StreamCommands(grpc::ServerContext* context, const v1::StreamCommandsRequest* request,
                                               grpc::ServerWriter<v1::StreamCommandsResponse>* writer) {
  // A vehicle with an open command stream is never forgotten (Controller's eviction). The stream is counted
  // under the lock that found its controller still in the table: a vehicle forgotten in between (a frame of
  // another could make room) would leave the stream on a controller that nothing ticks.
  absl::StatusOr<std::shared_ptr<VehicleController>> controller;
  const auto count_stream = [this, &request, &controller](int change) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = vehicles_.find(request->vehicle_id());
    if (it == vehicles_.end() || it->second.controller != *controller) return false;
    it->second.command_streams += change;
    return true;
  };
  bool counted = false;
  for (int attempt = 0; attempt < 2 && !counted; ++attempt) {
    controller = Controller(request->vehicle_id(), true);
    if (!controller.ok()) return ToGrpcStatus(controller.status());
    counted = count_stream(+1);
  }
  if (!counted) {
    return grpc::Status(grpc::UNAVAILABLE, "the vehicle was forgotten twice while its stream opened; open it again");
  }
  uint64_t seen = 0;
  while (!context->IsCancelled() && !stopping_) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ticked_.wait_for(lock, std::chrono::milliseconds(200), [&] { return tick_ != seen || stopping_; });
      if (tick_ == seen) continue;
      seen = tick_;
      HeardFromLocked(request->vehicle_id());
    }
    const ControlOutput output = (*controller)->last_output();
    v1::StreamCommandsResponse response;
    *response.mutable_command() = CommandToProto(output, WallNowNs());
    response.set_mode(ModeToProto(output.mode));
    if (!writer->Write(response)) break;
  }
  count_stream(-1);
  if (stopping_) return grpc::Status(grpc::UNAVAILABLE, "navigation is shutting down; the vehicle must stop");
  return grpc::Status::OK;
}

grpc::Status NavigationService::SetMode(grpc::ServerContext*, const v1::SetModeRequest* request,
                                        v1::SetModeResponse* response) {
  if (request->mode() == v1::NAVIGATION_MODE_UNSPECIFIED || !v1::NavigationMode_IsValid(request->mode())) {
    return grpc::Status(grpc::INVALID_ARGUMENT, absl::StrCat("mode must be IDLE, MANUAL, EXPLORE or STOPPED; got ",
                                                             static_cast<int>(request->mode())));
  }
  // An unknown id is NOT_FOUND, as for Stop and Move: a mistyped id must not become a vehicle that was told a
  // mode (until 2026-12-25 it did, and answered OK; found in review).
  absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(request->vehicle_id(), false);
  if (!controller.ok()) return ToGrpcStatus(controller.status());
  (*controller)->SetMode(ModeFromProto(request->mode()));
  spdlog::info("{}: mode {}", request->vehicle_id(), ModeName((*controller)->mode()));
  response->set_mode(ModeToProto((*controller)->mode()));
  return grpc::Status::OK;
}

grpc::Status NavigationService::Move(grpc::ServerContext*, const v1::MoveRequest* request, v1::MoveResponse* response) {
  MoveRequestSpec spec;
  switch (request->direction()) {
    case v1::MOVE_DIRECTION_FORWARD: spec.direction = MoveDirection::kForward; break;
    case v1::MOVE_DIRECTION_BACKWARD: spec.direction = MoveDirection::kBackward; break;
    case v1::MOVE_DIRECTION_LEFT: spec.direction = MoveDirection::kLeft; break;
    case v1::MOVE_DIRECTION_RIGHT: spec.direction = MoveDirection::kRight; break;
    default: return grpc::Status(grpc::INVALID_ARGUMENT, "direction must be FORWARD, BACKWARD, LEFT or RIGHT");
  }
  if (request->extent_case() == v1::MoveRequest::kMetres) {
    if (!(request->metres() > 0)) return grpc::Status(grpc::INVALID_ARGUMENT, "metres must be positive");
    spec.metres = request->metres();
  } else {
    switch (request->amount()) {
      case v1::MOVE_AMOUNT_LITTLE: spec.amount = MoveAmount::kLittle; break;
      case v1::MOVE_AMOUNT_LOT: spec.amount = MoveAmount::kLot; break;
      case v1::MOVE_AMOUNT_UNSPECIFIED:
      case v1::MOVE_AMOUNT_NORMAL: spec.amount = MoveAmount::kNormal; break;
      default:
        return grpc::Status(grpc::INVALID_ARGUMENT,
                            absl::StrCat("amount must be LITTLE, NORMAL or LOT (or unset); got ",
                                         static_cast<int>(request->amount())));
    }
  }
  // A move is planned from the vehicle's pose: a vehicle navigation has not heard of has none.
  absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(request->vehicle_id(), false);
  if (!controller.ok()) return ToGrpcStatus(controller.status());
  absl::StatusOr<std::vector<int>> actions = (*controller)->Move(spec);
  if (!actions.ok()) return grpc::Status(grpc::INVALID_ARGUMENT, std::string(actions.status().message()));
  const int64_t now_ns = WallNowNs();
  for (int action : *actions) {
    ControlOutput output;
    output.action = action;
    const absl::StatusOr<kinematics::DriveCommand> command = kinematics::CommandForAction(action);
    if (command.ok()) {
      output.speed_mps = command->speed_mps;
      output.steering_rad = command->steering_rad;
    }
    *response->add_planned() = CommandToProto(output, now_ns);
  }
  return grpc::Status::OK;
}

grpc::Status NavigationService::Stop(grpc::ServerContext*, const v1::StopRequest* request, v1::StopResponse* response) {
  const std::string source = request->source().empty() ? "unnamed" : request->source();
  if (request->vehicle_id().empty()) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, entry] : vehicles_) {
      entry.controller->Stop(source);
      response->add_stopped_vehicle_ids(id);
    }
  } else {
    // An unknown id is refused, not made a new stopped vehicle: a mistyped id must not be told it stopped
    // something while the real vehicle drives on.
    absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(request->vehicle_id(), false);
    if (!controller.ok()) {
      return ToGrpcStatus(absl::Status(controller.status().code(),
                                       absl::StrCat(controller.status().message(), "; nothing was stopped")));
    }
    (*controller)->Stop(source);
    response->add_stopped_vehicle_ids(request->vehicle_id());
  }
  spdlog::info("stop from {}: {} vehicle(s)", source, response->stopped_vehicle_ids_size());
  return grpc::Status::OK;
}

grpc::Status NavigationService::GetStatus(grpc::ServerContext*, const v1::GetStatusRequest* request,
                                          v1::GetStatusResponse* response) {
  absl::StatusOr<std::shared_ptr<VehicleController>> controller = Controller(request->vehicle_id(), false);
  if (!controller.ok()) return ToGrpcStatus(controller.status());
  const ControlOutput output = (*controller)->last_output();
  response->set_vehicle_id(request->vehicle_id());
  response->set_mode(ModeToProto((*controller)->mode()));
  *response->mutable_pose() = rackscan::ToProto((*controller)->pose(), "map");
  *response->mutable_last_command() = CommandToProto(output, WallNowNs());
  response->set_explore_areas(static_cast<uint32_t>((*controller)->explore_area_count()));
  response->set_dynamic_vehicles(static_cast<uint32_t>((*controller)->dynamic_vehicle_count()));
  response->set_safety_reason(output.safety_reason.empty() && (*controller)->mode() == Mode::kStopped
                                  ? "stopped by " + (*controller)->stop_source()
                                  : output.safety_reason);
  return grpc::Status::OK;
}

NavigationService::ContextRegistration::ContextRegistration(NavigationService* service, grpc::ClientContext* context)
    : service_(service), context_(context) {
  std::lock_guard<std::mutex> lock(service_->contexts_mutex_);
  service_->active_contexts_.insert(context_);
  if (service_->stopping_) context_->TryCancel();
}

NavigationService::ContextRegistration::~ContextRegistration() {
  std::lock_guard<std::mutex> lock(service_->contexts_mutex_);
  service_->active_contexts_.erase(context_);
}

void NavigationService::SleepUnlessStopping(std::chrono::milliseconds duration) {
  std::unique_lock<std::mutex> lock(stopping_mutex_);
  stopping_changed_.wait_for(lock, duration, [this] { return stopping_.load(); });
}

void NavigationService::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(stopping_mutex_);
    if (stopping_.exchange(true)) return;
  }
  stopping_changed_.notify_all();
  {
    std::lock_guard<std::mutex> lock(contexts_mutex_);
    for (grpc::ClientContext* context : active_contexts_) context->TryCancel();
  }
  // Taken once so that no command stream is between testing stopping_ and waiting when the notification goes out.
  { std::lock_guard<std::mutex> lock(mutex_); }
  ticked_.notify_all();
  if (control_thread_.joinable()) control_thread_.join();
  if (sensing_) sensing_->Stop();
  for (auto& thread : input_threads_) thread.join();
  input_threads_.clear();
  // The thread that starts followers has ended, so no follower is added after this. They are joined without
  // the lock, which each takes as its call ends.
  std::map<std::string, std::unique_ptr<Follower>> followers;
  {
    std::lock_guard<std::mutex> lock(followers_mutex_);
    followers.swap(vehicle_followers_);
  }
  for (auto& [id, follower] : followers) follower->thread.join();
}

}  // namespace rackscan::navigation
