#include "common/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(MetricsRegistryTest, CountsRpcsPerMethodAndCodeWithHistogram) {
  MetricsRegistry registry("sensing");
  registry.RecordRpc("/rackscan.v1.SensingService/GetLatest", grpc::OK, 0.002);
  registry.RecordRpc("/rackscan.v1.SensingService/GetLatest", grpc::OK, 0.2);
  registry.RecordRpc("/rackscan.v1.SensingService/GetLatest", grpc::NOT_FOUND, 0.0001);
  const std::string text = registry.RenderText();
  EXPECT_THAT(text, HasSubstr("rackscan_rpc_requests_total{service=\"sensing\",method=\"/rackscan.v1.SensingService/"
                              "GetLatest\",code=\"OK\"} 2"));
  EXPECT_THAT(text, HasSubstr("code=\"NOT_FOUND\"} 1"));
  EXPECT_THAT(text, HasSubstr("rackscan_rpc_latency_seconds_count{service=\"sensing\",method=\"/rackscan.v1."
                              "SensingService/GetLatest\"} 3"));
  // 0.0001 and 0.002 are at or under 0.0025 s; 0.2 is not.
  EXPECT_THAT(text, HasSubstr("GetLatest\",le=\"0.0025\"} 2"));
}

TEST(MetricsRegistryTest, MethodsNotServedShareOneLabel) {
  MetricsRegistry registry("sensing");
  for (int i = 0; i < 50; ++i) registry.RecordRpc("/scanner.Probe/M" + std::to_string(i), grpc::UNIMPLEMENTED, 0.0);
  const std::string text = registry.RenderText();
  EXPECT_THAT(text, HasSubstr("method=\"unserved\",code=\"UNIMPLEMENTED\"} 50"));
  EXPECT_THAT(text, Not(HasSubstr("scanner.Probe")));
}

TEST(MetricsRegistryTest, RendersGaugesWithLabels) {
  MetricsRegistry registry("sensing");
  registry.SetGauge("subscribers", "Open subscriptions.", "vehicle", "agv-1", 3);
  const std::string text = registry.RenderText();
  EXPECT_THAT(text, HasSubstr("# TYPE rackscan_subscribers gauge"));
  EXPECT_THAT(text, HasSubstr("rackscan_subscribers{service=\"sensing\",vehicle=\"agv-1\"} 3"));
}

}  // namespace
}  // namespace rackscan
