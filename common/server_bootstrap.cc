#include "common/server_bootstrap.h"

#include <signal.h>

#include <chrono>
#include <cmath>
#include <fstream>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

constexpr char kDefaultListenAddress[] = "127.0.0.1:0";
constexpr int32_t kDefaultMaxMessageBytes = 64 * 1024 * 1024;
constexpr double kDefaultShutdownGraceS = 5.0;
constexpr double kDefaultKeepaliveTimeS = 20.0;
constexpr double kDefaultKeepaliveTimeoutS = 10.0;
// The keepalive range accepted, seconds: a ping at most once a second (gRPC's clients are told to back off
// below 5 s of the server's own pings anyway), an answer awaited at least 0.1 s, neither beyond a day.
constexpr double kMinKeepaliveTimeS = 1.0;
constexpr double kMinKeepaliveTimeoutS = 0.1;
constexpr double kMaxKeepaliveS = 86400.0;
constexpr auto kSignalPollInterval = std::chrono::milliseconds(100);

std::string HostOf(const std::string& address) {
  std::string host = address.substr(0, address.rfind(':'));
  if (host == "0.0.0.0" || host == "[::]") return "127.0.0.1";
  return host;
}

}  // namespace

v1::ServerOptions WithServerDefaults(v1::ServerOptions options) {
  if (options.listen_address().empty()) options.set_listen_address(kDefaultListenAddress);
  if (options.max_message_bytes() == 0) options.set_max_message_bytes(kDefaultMaxMessageBytes);
  if (options.shutdown_grace_s() == 0) options.set_shutdown_grace_s(kDefaultShutdownGraceS);
  if (options.keepalive_time_s() == 0) options.set_keepalive_time_s(kDefaultKeepaliveTimeS);
  if (options.keepalive_timeout_s() == 0) options.set_keepalive_timeout_s(kDefaultKeepaliveTimeoutS);
  return options;
}

bool IsHostPort(const std::string& address) {
  const size_t colon = address.rfind(':');
  int port = -1;
  return colon != std::string::npos && colon > 0 && absl::SimpleAtoi(address.substr(colon + 1), &port) &&
         port >= 0 && port <= 65535;
}

absl::Status ValidateServerOptions(const v1::ServerOptions& options, const std::string& field_path) {
  if (!IsHostPort(options.listen_address())) {
    return absl::InvalidArgumentError(absl::StrCat(field_path, ".listen_address: '", options.listen_address(),
                                                   "' must be host:port with a port in 0..65535"));
  }
  if (!options.metrics_address().empty() && !IsHostPort(options.metrics_address())) {
    return absl::InvalidArgumentError(absl::StrCat(field_path, ".metrics_address: '", options.metrics_address(),
                                                   "' must be host:port or empty"));
  }
  if (options.max_message_bytes() < 1024) {
    return absl::InvalidArgumentError(
        absl::StrCat(field_path, ".max_message_bytes: ", options.max_message_bytes(), " is below 1024 bytes"));
  }
  if (!(options.shutdown_grace_s() > 0 && options.shutdown_grace_s() <= 600)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field_path, ".shutdown_grace_s: ", options.shutdown_grace_s(), " must be in (0, 600] seconds"));
  }
  // Milliseconds in an int for gRPC: a day fits, 1e12 s wrapped round to a ping every millisecond, and below a
  // millisecond the value became 0 (a ping, or a dead connection, at once).
  if (!(options.keepalive_time_s() >= kMinKeepaliveTimeS && options.keepalive_time_s() <= kMaxKeepaliveS)) {
    return absl::InvalidArgumentError(absl::StrCat(field_path, ".keepalive_time_s: ", options.keepalive_time_s(),
                                                   " must be in [", kMinKeepaliveTimeS, ", ", kMaxKeepaliveS,
                                                   "] seconds"));
  }
  if (!(options.keepalive_timeout_s() >= kMinKeepaliveTimeoutS && options.keepalive_timeout_s() <= kMaxKeepaliveS)) {
    return absl::InvalidArgumentError(absl::StrCat(field_path, ".keepalive_timeout_s: ", options.keepalive_timeout_s(),
                                                   " must be in [", kMinKeepaliveTimeoutS, ", ", kMaxKeepaliveS,
                                                   "] seconds"));
  }
  return absl::OkStatus();
}

bool TakePendingTerminationSignal() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  const timespec no_wait{0, 0};
  const int signal = sigtimedwait(&signals, nullptr, &no_wait);
  return signal == SIGTERM || signal == SIGINT;
}

void ServerBootstrap::BlockTerminationSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
}

ServerBootstrap::ServerBootstrap(std::string service_name, v1::ServerOptions options)
    : service_name_(std::move(service_name)),
      options_(WithServerDefaults(std::move(options))),
      metrics_(service_name_),
      metrics_server_(&metrics_) {}

ServerBootstrap::~ServerBootstrap() {
  if (server_ && !stopped_) {
    server_->Shutdown(std::chrono::system_clock::now());
    server_->Wait();
  }
}

void ServerBootstrap::AddService(grpc::Service* service) { services_.push_back(service); }

void ServerBootstrap::AddShutdownHook(std::function<void()> hook) { shutdown_hooks_.push_back(std::move(hook)); }

absl::Status ServerBootstrap::Start() {
  if (absl::Status status = ValidateServerOptions(options_, "server"); !status.ok()) return status;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options_.listen_address(), grpc::InsecureServerCredentials(), &grpc_port_);
  // gRPC sets SO_REUSEPORT on Linux by default: a second instance would bind the same port and the kernel
  // would share the clients between the two (two sensing hubs, each with part of the fleet).
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.SetMaxReceiveMessageSize(options_.max_message_bytes());
  builder.SetMaxSendMessageSize(options_.max_message_bytes());
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(std::lround(options_.keepalive_time_s() * 1000)));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                             static_cast<int>(std::lround(options_.keepalive_timeout_s() * 1000)));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  // Clients may ping as often as every 5 s without being told to back off.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
  for (grpc::Service* service : services_) builder.RegisterService(service);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(metrics_.MakeInterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  server_ = builder.BuildAndStart();
  if (!server_ || grpc_port_ == 0) {
    return absl::UnavailableError(
        absl::StrCat(service_name_, ": cannot listen on '", options_.listen_address(), "' (in use or not local?)"));
  }
  if (!options_.metrics_address().empty()) {
    absl::StatusOr<int> port = metrics_server_.Start(options_.metrics_address());
    if (!port.ok()) return port.status();
    metrics_port_ = *port;
  }
  if (!options_.ports_file().empty()) {
    const std::string temporary = options_.ports_file() + ".tmp";
    {
      std::ofstream file(temporary);
      file << "grpc=" << grpc_address();
      if (metrics_port_ != 0) file << " metrics=" << HostOf(options_.metrics_address()) << ":" << metrics_port_;
      file << "\n";
      if (!file) return absl::UnavailableError(absl::StrCat("cannot write ports file '", temporary, "'"));
    }
    // Renamed into place so a reader never sees half a file.
    if (std::rename(temporary.c_str(), options_.ports_file().c_str()) != 0) {
      return absl::UnavailableError(absl::StrCat("cannot write ports file '", options_.ports_file(), "'"));
    }
  }
  server_->GetHealthCheckService()->SetServingStatus(true);
  spdlog::info("serving on {} (metrics {})", grpc_address(),
               metrics_port_ == 0 ? std::string("off") : absl::StrCat("port ", metrics_port_));
  return absl::OkStatus();
}

std::string ServerBootstrap::grpc_address() const {
  return absl::StrCat(HostOf(options_.listen_address()), ":", grpc_port_);
}

void ServerBootstrap::RequestShutdown() { shutdown_requested_ = true; }

void ServerBootstrap::WaitForShutdown() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  const auto poll_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(kSignalPollInterval).count();
  const timespec timeout{0, static_cast<long>(poll_ns)};
  while (!shutdown_requested_) {
    const int signal = sigtimedwait(&signals, nullptr, &timeout);
    if (signal == SIGTERM || signal == SIGINT) {
      spdlog::info("received {}, shutting down", signal == SIGTERM ? "SIGTERM" : "SIGINT");
      break;
    }
  }
  if (!server_ || stopped_) return;
  server_->GetHealthCheckService()->SetServingStatus(false);
  for (const auto& hook : shutdown_hooks_) hook();
  const auto grace = std::chrono::duration_cast<std::chrono::system_clock::duration>(
      std::chrono::duration<double>(options_.shutdown_grace_s()));
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
  metrics_server_.Stop();
  stopped_ = true;
  spdlog::info("stopped");
}

}  // namespace rackscan
