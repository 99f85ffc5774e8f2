// rackscan-replay --log FILE --sensing HOST:PORT [--speed X] [--vehicle ID] [--restamp]
// Publishes a recorded frame log to sensing as a vehicle. --speed 1 keeps the recorded timing, 2 plays twice
// as fast, 0 as fast as sensing accepts. --restamp shifts stamps to start now (for a sensing that already
// saw the log's stamps). Exit codes: 0 done, 1 a frame was rejected or sensing unreachable, 2 usage or bad log.

#include <chrono>
#include <iostream>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "common/logging.h"
#include "common/sensing_client.h"
#include "services/sensing/frame_log.h"

ABSL_FLAG(std::string, log, "", "Frame log to replay.");
ABSL_FLAG(std::string, sensing, "127.0.0.1:50051", "host:port of sensing.");
ABSL_FLAG(double, speed, 1.0, "Playback speed factor; 0 = as fast as possible.");
ABSL_FLAG(std::string, vehicle, "", "Publish as this vehicle id instead of the recorded one.");
ABSL_FLAG(bool, restamp, false, "Shift stamps so the first frame is stamped now.");

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage("rackscan-replay --log FILE --sensing HOST:PORT [--speed X] [--vehicle ID]");
  absl::ParseCommandLine(argc, argv);
  rackscan::InitLogging("replay");
  const double speed = absl::GetFlag(FLAGS_speed);
  if (absl::GetFlag(FLAGS_log).empty() || !(speed >= 0)) {
    std::cerr << "rackscan-replay: --log is required and --speed must be >= 0\n";
    return 2;
  }
  auto reader = rackscan::sensing::FrameLogReader::Open(absl::GetFlag(FLAGS_log));
  if (!reader.ok()) {
    std::cerr << "rackscan-replay: " << reader.status().message() << "\n";
    return 2;
  }
  rackscan::FramePublisher publisher(absl::GetFlag(FLAGS_sensing), rackscan::ReconnectOptions());
  const auto wall_start = std::chrono::steady_clock::now();
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch()).count();
  int64_t first_stamp_ns = -1;
  uint64_t sent = 0;
  while (true) {
    auto next = reader->Next();
    if (!next.ok()) {
      std::cerr << "rackscan-replay: " << next.status().message() << "\n";
      return 2;
    }
    if (!next->has_value()) break;
    rackscan::v1::Frame& frame = **next;
    if (first_stamp_ns < 0) first_stamp_ns = frame.stamp_ns();
    const int64_t offset_ns = frame.stamp_ns() - first_stamp_ns;
    if (speed > 0) {
      std::this_thread::sleep_until(wall_start + std::chrono::nanoseconds(static_cast<int64_t>(offset_ns / speed)));
    }
    if (!absl::GetFlag(FLAGS_vehicle).empty()) frame.set_vehicle_id(absl::GetFlag(FLAGS_vehicle));
    if (absl::GetFlag(FLAGS_restamp)) {
      // Every stamp moves by the same shift, so a pose measured 50 ms before its frame stays 50 ms before it.
      const int64_t shift_ns = now_ns + offset_ns - frame.stamp_ns();
      frame.set_stamp_ns(frame.stamp_ns() + shift_ns);
      if (frame.has_pose()) frame.mutable_pose()->set_stamp_ns(frame.pose().stamp_ns() + shift_ns);
    }
    const absl::Status status =
        publisher.Publish(frame, std::chrono::system_clock::now() + std::chrono::seconds(10));
    if (!status.ok()) {
      std::cerr << "rackscan-replay: " << status.message() << "\n";
      return 1;
    }
    ++sent;
  }
  const absl::Status closed = publisher.Close();
  std::cout << "replayed " << sent << " frames, " << publisher.acked() << " acknowledged, " << publisher.rejected()
            << " rejected\n";
  if (!closed.ok()) std::cerr << "rackscan-replay: " << closed.message() << "\n";
  return closed.ok() && publisher.rejected() == 0 && publisher.acked() == sent ? 0 : 1;
}
