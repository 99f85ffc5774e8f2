#ifndef RACKSCAN_SERVICES_NAVIGATION_NAVIGATION_SERVICE_H_
#define RACKSCAN_SERVICES_NAVIGATION_NAVIGATION_SERVICE_H_

// The thin gRPC adapter of navigation (rackscan.v1.NavigationService) over one VehicleController per vehicle.
// A control thread ticks every controller at the control rate; StreamCommands streams send each tick's command.
// Inputs: lidar + pose from sensing (FrameSubscriber), dynamic vehicles from vehicle detection, uncertain areas
// from inventory mapping; each is optional and reconnects on its own.

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/channel.h>

#include "absl/status/statusor.h"
#include "common/sensing_client.h"
#include "rackscan/v1/navigation.grpc.pb.h"
#include "rackscan/v1/navigation_options.pb.h"
#include "services/navigation/vehicle_controller.h"

namespace rackscan::navigation {

// Fills defaults and checks ranges; INVALID_ARGUMENT names the field.
absl::StatusOr<v1::NavigationOptions> ResolveNavigationOptions(v1::NavigationOptions options);

class NavigationService final : public v1::NavigationService::Service {
 public:
  static absl::StatusOr<std::unique_ptr<NavigationService>> Create(const v1::NavigationOptions& options);
  ~NavigationService() override;

  grpc::Status StreamCommands(grpc::ServerContext* context, const v1::StreamCommandsRequest* request,
                              grpc::ServerWriter<v1::StreamCommandsResponse>* writer) override;
  grpc::Status SetMode(grpc::ServerContext* context, const v1::SetModeRequest* request,
                       v1::SetModeResponse* response) override;
  grpc::Status Move(grpc::ServerContext* context, const v1::MoveRequest* request, v1::MoveResponse* response) override;
  grpc::Status Stop(grpc::ServerContext* context, const v1::StopRequest* request, v1::StopResponse* response) override;
  grpc::Status GetStatus(grpc::ServerContext* context, const v1::GetStatusRequest* request,
                         v1::GetStatusResponse* response) override;

  // Starts the control loop and the input clients.
  void Start();
  // Stops them and ends every open stream; call before the server's Shutdown.
  void Shutdown();

 private:
  // One per known vehicle: its thread, and the call it has open (so that the vehicle's eviction can end it).
  struct Follower {
    std::thread thread;
    grpc::ClientContext* open_call = nullptr;  // guarded by followers_mutex_
    std::atomic<bool> done{false};             // the thread has returned and may be joined
  };
  NavigationService(v1::NavigationOptions options, kinematics::BicycleModel model);
  // The vehicle's controller. With `create`, an unknown vehicle gets one; when max_vehicles are known, the one
  // silent longest (no sensing frame, no command stream) for at least forget_silent_vehicle_after_s makes room,
  // else RESOURCE_EXHAUSTED. Shared: an evicted controller lives on for the calls that still hold it.
  absl::StatusOr<std::shared_ptr<VehicleController>> Controller(const std::string& vehicle_id, bool create);
  // Notes that the vehicle was heard from now (guarded by mutex_).
  void HeardFromLocked(const std::string& vehicle_id);
  void ControlLoop();
  void OnSensingFrame(const v1::Frame& frame);
  // Follows vehicle detection's StreamDynamicVehicles for one vehicle until Shutdown, reconnecting with backoff,
  // and hands every report to that vehicle's controller.
  // Returns when the vehicle is forgotten (evicted) too.
  void FollowDynamicVehicles(const std::string& vehicle_id, const std::shared_ptr<grpc::Channel>& channel,
                             Follower* self);
  double NowS() const;
  // The options of every vehicle's controller, from options_.
  VehicleControllerOptions ControllerOptions() const;

  const v1::NavigationOptions options_;
  const kinematics::BicycleModel model_;
  MovePlanner planner_;
  SafetyMonitor safety_;
  const std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable ticked_;
  uint64_t tick_ = 0;
  struct VehicleEntry {
    std::shared_ptr<VehicleController> controller;
    double last_heard_s = 0.0;  // NowS() of its last sensing frame or command-stream tick
    int command_streams = 0;    // open StreamCommands calls
  };
  std::map<std::string, VehicleEntry> vehicles_;  // guarded by mutex_
  uint64_t policies_created_ = 0;  // each new vehicle's policy gets the next seed (guarded by mutex_)
  // The latest uncertain areas from inventory mapping, for vehicles that join after they came (guarded by
  // mutex_).
  std::vector<Cuboid> explore_areas_;
  std::atomic<bool> stopping_{false};
  // Waits `duration`, or less when Shutdown begins: the input threads' reconnect backoff (up to seconds) must
  // not hold up a shutdown.
  void SleepUnlessStopping(std::chrono::milliseconds duration);
  std::mutex stopping_mutex_;
  std::condition_variable stopping_changed_;
  std::thread control_thread_;
  std::unique_ptr<FrameSubscriber> sensing_;
  std::vector<std::thread> input_threads_;
  // Per vehicle id, the thread that follows its StreamDynamicVehicles (FollowDynamicVehicles).
  std::mutex followers_mutex_;
  std::map<std::string, std::unique_ptr<Follower>> vehicle_followers_;  // guarded by followers_mutex_
  // Client calls of the input threads, cancelled at Shutdown so the threads can be joined.
  class ContextRegistration {
   public:
    ContextRegistration(NavigationService* service, grpc::ClientContext* context);
    ~ContextRegistration();

   private:
    NavigationService* service_;
    grpc::ClientContext* context_;
  };
  std::mutex contexts_mutex_;
  std::set<grpc::ClientContext*> active_contexts_;
};

}  // namespace rackscan::navigation

#endif  // RACKSCAN_SERVICES_NAVIGATION_NAVIGATION_SERVICE_H_
