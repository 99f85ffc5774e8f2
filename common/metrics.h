#ifndef RACKSCAN_COMMON_METRICS_H_
#define RACKSCAN_COMMON_METRICS_H_

// Prometheus text-format metrics: request counts and latency histograms per RPC method and status code
// (recorded by a server interceptor), plus gauges a service sets itself. Thread-safe.

#include <array>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>

#include <grpcpp/support/server_interceptor.h>

#include "absl/status/statusor.h"

namespace httplib {
class Server;
}

namespace rackscan {

class MetricsRegistry {
 public:
  explicit MetricsRegistry(std::string service_name);

  // Records one finished RPC. `method` is the full name, e.g. "/rackscan.v1.SensingService/Subscribe"; every
  // call that ended UNIMPLEMENTED (a method not served) is labelled "unserved".
  void RecordRpc(const std::string& method, grpc::StatusCode code, double latency_s);
  // Sets a gauge `rackscan_<name>{service="...",<label_key>="<label_value>"}`; label_key may be empty.
  void SetGauge(const std::string& name, const std::string& help, const std::string& label_key,
                const std::string& label_value, double value);

  // The whole registry in the Prometheus text exposition format (version 0.0.4).
  std::string RenderText() const;

  // The interceptor factory to install on a grpc::ServerBuilder; it records into this registry, which must
  // outlive the server.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeInterceptorFactory();

 private:
  static constexpr std::array<double, 12> kLatencyBucketsS = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                              0.05,   0.1,   0.25,   0.5,   1.0,  5.0};
  struct Histogram {
    std::array<uint64_t, kLatencyBucketsS.size()> bucket_counts{};
    uint64_t count = 0;
    double sum_s = 0.0;
  };
  struct Gauge {
    std::string help;
    std::map<std::pair<std::string, std::string>, double> values;
  };

  const std::string service_name_;
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, uint64_t> requests_;  // (method, code) -> count
  std::map<std::string, Histogram> latency_;                           // method -> histogram
  std::map<std::string, Gauge> gauges_;
};

// Serves GET /metrics from a registry on its own thread. Stop() (or destruction) ends it.
class MetricsHttpServer {
 public:
  explicit MetricsHttpServer(const MetricsRegistry* registry);
  ~MetricsHttpServer();
  MetricsHttpServer(const MetricsHttpServer&) = delete;
  MetricsHttpServer& operator=(const MetricsHttpServer&) = delete;

  // Binds `address` (host:port, port 0 picks one) and returns the bound port.
  absl::StatusOr<int> Start(const std::string& address);
  void Stop();

 private:
  const MetricsRegistry* registry_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
};

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_METRICS_H_
