// rackscan-eval sensing [--frames N] [--points P] [--subscribers K] [--seed S] --json
// Streams the same frames (2 x 64 x 1024 points + a 640x480 PNG by default) through a real sensing server to K
// subscribers, and the same bytes through a bare gRPC relay with the same fan-out, in one run; then sends
// malformed frames between good ones and reports each rejection with its reason.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <iostream>
#include <limits>
#include <mutex>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "common/sensing_client.h"
#include "common/server_bootstrap.h"
#include "raw_relay.grpc.pb.h"
#include "services/sensing/sensing_service.h"
#include "services/sensing/test_frames.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::sensing {
namespace {

constexpr uint32_t kSubscriberQueueFrames = 64;
constexpr auto kDeliveryTimeout = std::chrono::seconds(60);

// The baseline relay: each subscriber gets every chunk through a bounded queue, nothing is parsed.
class RawRelayService final : public bench::RawRelay::Service {
 public:
  grpc::Status Publish(grpc::ServerContext* context,
                       grpc::ServerReaderWriter<bench::RawAck, bench::RawChunk>* stream) override {
    auto chunk = std::make_shared<bench::RawChunk>();
    uint64_t sequence = 0;
    while (!context->IsCancelled() && stream->Read(chunk.get())) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (auto& queue : queues_) {
          if (queue.size() >= kSubscriberQueueFrames) queue.pop_front();
          queue.push_back(chunk);
        }
      }
      ready_.notify_all();
      chunk = std::make_shared<bench::RawChunk>();
      bench::RawAck ack;
      ack.set_sequence(sequence++);
      if (!stream->Write(ack)) break;
    }
    return grpc::Status::OK;
  }

  grpc::Status Subscribe(grpc::ServerContext* context, const bench::RawSubscribeRequest*,
                         grpc::ServerWriter<bench::RawChunk>* writer) override {
    size_t index;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      index = queues_.size();
      queues_.emplace_back();
    }
    writer->SendInitialMetadata();
    while (!context->IsCancelled() && !stopping_) {
      std::shared_ptr<bench::RawChunk> chunk;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait_for(lock, std::chrono::milliseconds(100), [&] { return !queues_[index].empty() || stopping_; });
        if (queues_[index].empty()) continue;
        chunk = queues_[index].front();
        queues_[index].pop_front();
      }
      if (!writer->Write(*chunk)) break;
    }
    return grpc::Status::OK;
  }

  void Stop() {
    stopping_ = true;
    ready_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::deque<std::shared_ptr<bench::RawChunk>>> queues_;
  std::atomic<bool> stopping_{false};
};

struct RunFigures {
  double seconds = 0;
  uint64_t delivered = 0;  // summed over subscribers
  uint64_t dropped = 0;
  uint64_t rejected = 0;
};

std::chrono::system_clock::time_point In(std::chrono::seconds seconds) {
  return std::chrono::system_clock::now() + seconds;
}

RunFigures RunThroughSensing(const std::vector<v1::Frame>& frames, int subscribers) {
  FrameHub hub(FrameHubOptions{});
  v1::SensingOptions options = *ResolveSensingOptions(v1::SensingOptions());
  auto service = SensingService::Create(options, &hub);
  ServerBootstrap bootstrap("sensing-eval", options.server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&] { (*service)->Shutdown(); });
  if (!bootstrap.Start().ok()) return {};
  std::atomic<uint64_t> delivered{0};
  std::vector<std::unique_ptr<FrameSubscriber>> clients;
  for (int i = 0; i < subscribers; ++i) {
    FrameSubscriber::Options subscriber_options;
    subscriber_options.address = bootstrap.grpc_address();
    subscriber_options.queue_frames = kSubscriberQueueFrames;
    clients.push_back(std::make_unique<FrameSubscriber>(
        subscriber_options, [&delivered](const v1::Frame&, uint64_t) { ++delivered; }));
    clients.back()->Start();
  }
  while (true) {
    bool all_connected = true;
    for (const auto& client : clients) all_connected = all_connected && client->connections() > 0;
    if (all_connected) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  FramePublisher publisher(bootstrap.grpc_address(), ReconnectOptions());
  const auto start = std::chrono::steady_clock::now();
  for (const v1::Frame& frame : frames) (void)publisher.Publish(frame, In(std::chrono::seconds(10)));
  (void)publisher.Close();
  const uint64_t expected = frames.size() * subscribers;
  uint64_t dropped = 0;
  const auto deadline = std::chrono::steady_clock::now() + kDeliveryTimeout;
  while (std::chrono::steady_clock::now() < deadline) {
    dropped = 0;
    for (const auto& client : clients) dropped += client->frames_dropped();
    if (delivered + dropped >= expected) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  RunFigures figures;
  figures.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  figures.delivered = delivered;
  figures.dropped = dropped;
  figures.rejected = publisher.rejected();
  for (auto& client : clients) client->Stop();
  bootstrap.RequestShutdown();
  bootstrap.WaitForShutdown();
  return figures;
}

RunFigures RunThroughRawRelay(const std::vector<std::string>& payloads, int subscribers) {
  RawRelayService relay;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&relay);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  grpc::ChannelArguments arguments;
  arguments.SetMaxReceiveMessageSize(64 << 20);
  std::atomic<uint64_t> delivered{0};
  std::vector<std::thread> readers;
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::atomic<int> connected{0};
  for (int i = 0; i < subscribers; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    readers.emplace_back([&, context = contexts.back().get()] {
      // One channel per subscriber, as FrameSubscriber has.
      auto stub = bench::RawRelay::NewStub(
          grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), arguments));
      auto reader = stub->Subscribe(context, bench::RawSubscribeRequest());
      reader->WaitForInitialMetadata();
      ++connected;
      bench::RawChunk chunk;
      while (reader->Read(&chunk)) ++delivered;
      (void)reader->Finish();
    });
  }
  while (connected < subscribers) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  auto stub = bench::RawRelay::NewStub(grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), arguments));
  const auto start = std::chrono::steady_clock::now();
  {
    grpc::ClientContext context;
    auto stream = stub->Publish(&context);
    std::thread acks([&] {
      bench::RawAck ack;
      while (stream->Read(&ack)) {
      }
    });
    bench::RawChunk chunk;
    for (const std::string& payload : payloads) {
      chunk.set_payload(payload);
      stream->Write(chunk);
    }
    stream->WritesDone();
    acks.join();
    (void)stream->Finish();
  }
  const uint64_t expected = payloads.size() * subscribers;
  const auto deadline = std::chrono::steady_clock::now() + kDeliveryTimeout;
  while (delivered < expected && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  RunFigures figures;
  figures.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  figures.delivered = delivered;
  figures.dropped = expected - std::min<uint64_t>(expected, delivered);
  relay.Stop();
  for (auto& context : contexts) context->TryCancel();
  for (auto& reader : readers) reader.join();
  server->Shutdown(std::chrono::system_clock::now());
  return figures;
}

nlohmann::json CheckMalformedFrames(const v1::Frame& good_template) {
  FrameHub hub(FrameHubOptions{});
  v1::SensingOptions options = *ResolveSensingOptions(v1::SensingOptions());
  auto service = SensingService::Create(options, &hub);
  ServerBootstrap bootstrap("sensing-eval", options.server());
  bootstrap.AddService(service->get());
  bootstrap.AddShutdownHook([&] { (*service)->Shutdown(); });
  if (!bootstrap.Start().ok()) return nlohmann::json::array();

  struct Case {
    std::string name;
    v1::Frame frame;
    bool should_pass;
  };
  std::vector<Case> cases;
  int64_t stamp = 1000;
  auto good = [&] {
    v1::Frame frame = good_template;
    frame.set_stamp_ns(++stamp);
    return frame;
  };
  cases.push_back({"good", good(), true});
  v1::Frame nan_points = good();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_points.mutable_cloud()->mutable_data()->data() + 4, &nan, sizeof(nan));
  cases.push_back({"nan_points", nan_points, false});
  cases.push_back({"good", good(), true});
  v1::Frame truncated_image = good();
  truncated_image.mutable_image()->mutable_data()->resize(truncated_image.image().data().size() / 2);
  cases.push_back({"truncated_image", truncated_image, false});
  cases.push_back({"good", good(), true});
  v1::Frame wrong_cloud_size = good();
  wrong_cloud_size.mutable_cloud()->set_point_count(wrong_cloud_size.cloud().point_count() + 7);
  cases.push_back({"wrong_cloud_size", wrong_cloud_size, false});
  v1::Frame wrong_image_size = good();
  wrong_image_size.mutable_image()->set_width(wrong_image_size.image().width() * 2);
  cases.push_back({"wrong_image_size", wrong_image_size, false});
  v1::Frame oversized = good();
  oversized.mutable_cloud()->set_point_count(10000000);
  cases.push_back({"absurd_point_count", oversized, false});
  cases.push_back({"good", good(), true});
  v1::Frame late = good_template;
  late.set_stamp_ns(stamp - 1);
  cases.push_back({"late_stamp", late, false});
  cases.push_back({"good", good(), true});

  std::mutex acks_mutex;
  std::vector<v1::PublishFramesResponse> acks;
  {
    FramePublisher publisher(bootstrap.grpc_address(), ReconnectOptions(), [&](const v1::PublishFramesResponse& ack) {
      std::lock_guard<std::mutex> lock(acks_mutex);
      acks.push_back(ack);
    });
    for (const Case& c : cases) (void)publisher.Publish(c.frame, In(std::chrono::seconds(10)));
    (void)publisher.Close();
  }
  nlohmann::json results = nlohmann::json::array();
  for (size_t i = 0; i < cases.size(); ++i) {
    nlohmann::json entry = {{"case", cases[i].name}, {"expected_accepted", cases[i].should_pass}};
    if (i < acks.size()) {
      entry["accepted"] = acks[i].accepted();
      entry["rejection"] = v1::FrameRejection_Name(acks[i].rejection());
      entry["reason"] = acks[i].reason();
      entry["as_expected"] = acks[i].accepted() == cases[i].should_pass;
    } else {
      entry["accepted"] = nullptr;
      entry["as_expected"] = false;
    }
    results.push_back(entry);
  }
  bootstrap.RequestShutdown();
  bootstrap.WaitForShutdown();
  return results;
}

int RunSensingEval(const eval::EvalArgs& args) {
  const auto frames_flag = args.GetInt("frames", 150);
  const auto points_flag = args.GetInt("points", 2 * 64 * 1024);
  const auto subscribers_flag = args.GetInt("subscribers", 3);
  const auto seed_flag = args.GetSeed("seed", 1);
  const auto rounds_flag = args.GetInt("rounds", 3);
  const bool json = args.GetBool("json");
  for (const absl::Status& status :
       {frames_flag.status(), points_flag.status(), subscribers_flag.status(), seed_flag.status(),
        rounds_flag.status(), args.Finish()}) {
    if (!status.ok()) {
      std::cerr << "rackscan-eval sensing: " << status.message() << "\n";
      return 2;
    }
  }
  if (*frames_flag < 1 || *points_flag < 1 || *subscribers_flag < 1 || *rounds_flag < 1) {
    std::cerr << "rackscan-eval sensing: --frames, --points, --subscribers and --rounds must be positive\n";
    return 2;
  }
  TestFrameSpec spec;
  spec.points = static_cast<uint32_t>(*points_flag);
  spec.image_width = 640;
  spec.image_height = 480;
  spec.seed = static_cast<uint64_t>(*seed_flag);
  const v1::Frame template_frame = MakeTestFrame(spec);
  std::vector<v1::Frame> frames;
  std::vector<std::string> payloads;
  for (int64_t i = 0; i < *frames_flag; ++i) {
    v1::Frame frame = template_frame;
    frame.set_sequence(i);
    frame.set_stamp_ns(i + 1);
    payloads.push_back(frame.SerializeAsString());
    frames.push_back(std::move(frame));
  }
  const double frame_megabytes = payloads.front().size() / 1e6;
  std::cerr << "sensing eval: " << frames.size() << " frames of " << frame_megabytes << " MB to " << *subscribers_flag
            << " subscribers\n";
  const int subscribers = static_cast<int>(*subscribers_flag);
  // Rounds alternate baseline and sensing so load from other processes hits both alike; medians are reported.
  std::vector<RunFigures> raw_rounds;
  std::vector<RunFigures> sensing_rounds;
  for (int64_t round = 0; round < *rounds_flag; ++round) {
    raw_rounds.push_back(RunThroughRawRelay(payloads, subscribers));
    sensing_rounds.push_back(RunThroughSensing(frames, subscribers));
    std::cerr << "round " << round + 1 << ": raw " << raw_rounds.back().seconds << " s, sensing "
              << sensing_rounds.back().seconds << " s\n";
  }
  auto median = [](std::vector<RunFigures> rounds) {
    std::sort(rounds.begin(), rounds.end(), [](const RunFigures& a, const RunFigures& b) { return a.seconds < b.seconds; });
    return rounds[rounds.size() / 2];
  };
  const RunFigures raw = median(raw_rounds);
  const RunFigures sensing = median(sensing_rounds);
  uint64_t dropped_total = 0;
  uint64_t rejected_total = 0;
  for (const RunFigures& round : sensing_rounds) {
    dropped_total += round.dropped;
    rejected_total += round.rejected;
  }
  const nlohmann::json malformed = CheckMalformedFrames(template_frame);
  bool malformed_ok = !malformed.empty();
  for (const auto& entry : malformed) malformed_ok = malformed_ok && entry["as_expected"].get<bool>();

  const double sensing_fps = sensing.seconds > 0 ? frames.size() / sensing.seconds : 0;
  const double raw_fps = raw.seconds > 0 ? frames.size() / raw.seconds : 0;
  nlohmann::json result = {
      {"frames", frames.size()},
      {"subscribers", subscribers},
      {"points_per_frame", *points_flag},
      {"frame_megabytes", frame_megabytes},
      {"frames_per_second", sensing_fps},
      {"megabytes_per_second", sensing_fps * frame_megabytes},
      {"raw_grpc_frames_per_second", raw_fps},
      {"ratio_vs_raw_grpc", raw_fps > 0 ? sensing_fps / raw_fps : 0},
      {"delivered", sensing.delivered},
      {"dropped", dropped_total},
      {"rounds", *rounds_flag},
      {"raw_grpc_dropped", raw.dropped},
      {"rejected", rejected_total},
      {"malformed", malformed},
      {"malformed_all_as_expected", malformed_ok},
      {"seed", *seed_flag},
  };
  if (json) {
    std::cout << result.dump() << std::endl;
  } else {
    std::cout << result.dump(2) << std::endl;
  }
  if (sensing.delivered == 0 || raw.delivered == 0) {
    std::cerr << "rackscan-eval sensing: no frame was delivered; the run is not valid\n";
    return 1;
  }
  return malformed_ok && rejected_total == 0 ? 0 : 1;
}

RACKSCAN_EVAL_SUBCOMMAND("sensing", "sensing throughput vs a bare gRPC relay, and malformed-frame rejection",
                         RunSensingEval);

}  // namespace
}  // namespace rackscan::sensing
