#ifndef RACKSCAN_TESTS_INTEGRATION_COMMAND_STREAM_VEHICLE_H_
#define RACKSCAN_TESTS_INTEGRATION_COMMAND_STREAM_VEHICLE_H_

// A vehicle as navigation learns of one without sensing: an open StreamCommands call, read until destroyed.
// (SetMode on an unknown vehicle is NOT_FOUND.)

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "rackscan/v1/navigation.grpc.pb.h"

namespace rackscan::testing {

class CommandStreamVehicle {
 public:
  // Opens `vehicle_id`'s command stream on `stub`; true once its first command has come (within 10 s).
  bool Join(v1::NavigationService::Stub* stub, const std::string& vehicle_id) {
    context_.set_deadline(std::chrono::system_clock::now() + std::chrono::minutes(5));
    v1::StreamCommandsRequest request;
    request.set_vehicle_id(vehicle_id);
    reader_ = stub->StreamCommands(&context_, request);
    reading_ = std::thread([this] {
      v1::StreamCommandsResponse response;
      while (reader_->Read(&response)) commands_ = commands_ + 1;
      (void)reader_->Finish();
    });
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (commands_ == 0 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return commands_ > 0;
  }

  ~CommandStreamVehicle() {
    context_.TryCancel();
    if (reading_.joinable()) reading_.join();
  }

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReader<v1::StreamCommandsResponse>> reader_;
  std::atomic<int> commands_{0};
  std::thread reading_;
};

}  // namespace rackscan::testing

#endif  // RACKSCAN_TESTS_INTEGRATION_COMMAND_STREAM_VEHICLE_H_
