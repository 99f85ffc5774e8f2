#include "common/metrics.h"

#include <chrono>

#include <httplib.h>

#include "common/status_conversion.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace rackscan {
namespace {


// Times one RPC from its initial metadata to the status it sends.
class TimingInterceptor : public grpc::experimental::Interceptor {
 public:
  TimingInterceptor(MetricsRegistry* registry, std::string method)
      : registry_(registry), method_(std::move(method)), start_(std::chrono::steady_clock::now()) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      const double latency_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      registry_->RecordRpc(method_, methods->GetSendStatus().error_code(), latency_s);
    }
    methods->Proceed();
  }

 private:
  MetricsRegistry* registry_;
  std::string method_;
  std::chrono::steady_clock::time_point start_;
};

class TimingInterceptorFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit TimingInterceptorFactory(MetricsRegistry* registry) : registry_(registry) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    return new TimingInterceptor(registry_, info->method());
  }

 private:
  MetricsRegistry* registry_;
};

std::string Escape(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') out.push_back('\\');
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out.push_back(c);
  }
  return out;
}

const std::string kUnservedMethodLabel = "unserved";

}  // namespace

MetricsRegistry::MetricsRegistry(std::string service_name) : service_name_(std::move(service_name)) {}

void MetricsRegistry::RecordRpc(const std::string& called_method, grpc::StatusCode code, double latency_s) {
  // A method the server does not serve is whatever name a client sent: one label for all of them, so that a
  // scanner cannot add series without limit (found in review).
  const std::string& method = code == grpc::UNIMPLEMENTED ? kUnservedMethodLabel : called_method;
  std::lock_guard<std::mutex> lock(mutex_);
  ++requests_[{method, GrpcCodeName(code)}];
  Histogram& histogram = latency_[method];
  for (size_t i = 0; i < kLatencyBucketsS.size(); ++i) {
    if (latency_s <= kLatencyBucketsS[i]) ++histogram.bucket_counts[i];
  }
  ++histogram.count;
  histogram.sum_s += latency_s;
}

void MetricsRegistry::SetGauge(const std::string& name, const std::string& help, const std::string& label_key,
                               const std::string& label_value, double value) {
  std::lock_guard<std::mutex> lock(mutex_);
  Gauge& gauge = gauges_[name];
  gauge.help = help;
  gauge.values[{label_key, label_value}] = value;
}

std::string MetricsRegistry::RenderText() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string service_label = absl::StrCat("service=\"", Escape(service_name_), "\"");
  std::string out;
  absl::StrAppend(&out, "# HELP rackscan_rpc_requests_total Finished RPCs by method and status code.\n",
                  "# TYPE rackscan_rpc_requests_total counter\n");
  for (const auto& [key, count] : requests_) {
    absl::StrAppend(&out, "rackscan_rpc_requests_total{", service_label, ",method=\"", Escape(key.first),
                    "\",code=\"", key.second, "\"} ", count, "\n");
  }
  absl::StrAppend(&out, "# HELP rackscan_rpc_latency_seconds RPC latency from metadata to status.\n",
                  "# TYPE rackscan_rpc_latency_seconds histogram\n");
  for (const auto& [method, histogram] : latency_) {
    const std::string labels = absl::StrCat(service_label, ",method=\"", Escape(method), "\"");
    for (size_t i = 0; i < kLatencyBucketsS.size(); ++i) {
      absl::StrAppend(&out, "rackscan_rpc_latency_seconds_bucket{", labels, ",le=\"", kLatencyBucketsS[i], "\"} ",
                      histogram.bucket_counts[i], "\n");
    }
    absl::StrAppend(&out, "rackscan_rpc_latency_seconds_bucket{", labels, ",le=\"+Inf\"} ", histogram.count, "\n",
                    "rackscan_rpc_latency_seconds_sum{", labels, "} ", histogram.sum_s, "\n",
                    "rackscan_rpc_latency_seconds_count{", labels, "} ", histogram.count, "\n");
  }
  for (const auto& [name, gauge] : gauges_) {
    absl::StrAppend(&out, "# HELP rackscan_", name, " ", gauge.help, "\n# TYPE rackscan_", name, " gauge\n");
    for (const auto& [label, value] : gauge.values) {
      std::string labels = service_label;
      if (!label.first.empty()) absl::StrAppend(&labels, ",", label.first, "=\"", Escape(label.second), "\"");
      absl::StrAppend(&out, "rackscan_", name, "{", labels, "} ", value, "\n");
    }
  }
  return out;
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MetricsRegistry::MakeInterceptorFactory() {
  return std::make_unique<TimingInterceptorFactory>(this);
}

MetricsHttpServer::MetricsHttpServer(const MetricsRegistry* registry) : registry_(registry) {}

MetricsHttpServer::~MetricsHttpServer() { Stop(); }

absl::StatusOr<int> MetricsHttpServer::Start(const std::string& address) {
  const size_t colon = address.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(address.substr(colon + 1), &port) || port < 0 ||
      port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat("metrics address '", address, "' must be host:port"));
  }
  const std::string host = address.substr(0, colon);
  server_ = std::make_unique<httplib::Server>();
  server_->Get("/metrics", [this](const httplib::Request&, httplib::Response& response) {
    response.set_content(registry_->RenderText(), "text/plain; version=0.0.4");
  });
  int bound_port = port;
  if (port == 0) {
    bound_port = server_->bind_to_any_port(host);
  } else if (!server_->bind_to_port(host, port)) {
    bound_port = -1;
  }
  if (bound_port <= 0) {
    server_.reset();
    return absl::UnavailableError(absl::StrCat("cannot bind the metrics endpoint to '", address, "'"));
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  return bound_port;
}

void MetricsHttpServer::Stop() {
  if (server_) server_->stop();
  if (thread_.joinable()) thread_.join();
  server_.reset();
}

}  // namespace rackscan
