#ifndef RACKSCAN_COMMON_SERVER_BOOTSTRAP_H_
#define RACKSCAN_COMMON_SERVER_BOOTSTRAP_H_

// The one server bootstrap every service uses: listen address, gRPC health service (overall and per
// service), server reflection, keepalive, message size limits, per-RPC metrics on a Prometheus endpoint, and
// graceful shutdown: SIGTERM/SIGINT -> NOT_SERVING -> shutdown hooks -> Shutdown(grace deadline) -> Wait().
// The signal is taken by sigtimedwait on the thread that calls WaitForShutdown, never in a signal handler.
//
// Lifecycle: BlockTerminationSignals() first in main (before any thread exists), then construct, AddService
// for each service, Start(), WaitForShutdown(). Not thread-safe before Start(); RequestShutdown() may be
// called from any thread.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "common/metrics.h"
#include "rackscan/v1/service_options.pb.h"

namespace rackscan {

// Fills unset fields with the defaults documented in service_options.proto.
v1::ServerOptions WithServerDefaults(v1::ServerOptions options);

// INVALID_ARGUMENT naming the bad field, prefixed by `field_path` (e.g. "server").
absl::Status ValidateServerOptions(const v1::ServerOptions& options, const std::string& field_path);

// True for "host:port" with a port in 0..65535 (the form every address option takes).
bool IsHostPort(const std::string& address);

// For processes that are not servers (the simulator, tools) but stop the same way: true once SIGTERM or SIGINT
// is pending (after BlockTerminationSignals), consuming it. Never blocks.
bool TakePendingTerminationSignal();

class ServerBootstrap {
 public:
  // Blocks SIGTERM and SIGINT in the calling thread and every thread it creates afterwards, so that only
  // WaitForShutdown receives them. Call at the top of main.
  static void BlockTerminationSignals();

  ServerBootstrap(std::string service_name, v1::ServerOptions options);
  ~ServerBootstrap();
  ServerBootstrap(const ServerBootstrap&) = delete;
  ServerBootstrap& operator=(const ServerBootstrap&) = delete;

  // Registers a service; it must outlive the bootstrap. Before Start() only.
  void AddService(grpc::Service* service);
  // Runs after the server reports NOT_SERVING and before Shutdown: wake blocked streams here.
  void AddShutdownHook(std::function<void()> hook);

  // Builds and starts the server and the metrics endpoint, writes the ports file if configured, and reports
  // SERVING. UNAVAILABLE when the address cannot be bound.
  absl::Status Start();

  // Blocks until SIGTERM, SIGINT or RequestShutdown(), then shuts down gracefully. Returns once every call
  // has finished or been cancelled at the grace deadline.
  void WaitForShutdown();
  void RequestShutdown();

  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }
  // host:port clients can dial.
  std::string grpc_address() const;
  MetricsRegistry& metrics() { return metrics_; }

 private:
  const std::string service_name_;
  const v1::ServerOptions options_;
  MetricsRegistry metrics_;
  MetricsHttpServer metrics_server_;
  std::vector<grpc::Service*> services_;
  std::vector<std::function<void()>> shutdown_hooks_;
  std::unique_ptr<grpc::Server> server_;
  std::atomic<bool> shutdown_requested_{false};
  bool stopped_ = false;
  int grpc_port_ = 0;
  int metrics_port_ = 0;
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_SERVER_BOOTSTRAP_H_
