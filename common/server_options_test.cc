#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/server_bootstrap.h"

namespace rackscan {
namespace {

using ::testing::HasSubstr;

TEST(ServerOptionsTest, DefaultsAreValid) {
  const v1::ServerOptions options = WithServerDefaults(v1::ServerOptions());
  EXPECT_EQ(options.listen_address(), "127.0.0.1:0");
  EXPECT_TRUE(ValidateServerOptions(options, "server").ok());
}

TEST(ServerOptionsTest, BadListenAddressIsNamedByPath) {
  v1::ServerOptions options = WithServerDefaults(v1::ServerOptions());
  options.set_listen_address("localhost");
  const absl::Status status = ValidateServerOptions(options, "server");
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("server.listen_address"));
  options.set_listen_address("127.0.0.1:70000");
  EXPECT_FALSE(ValidateServerOptions(options, "server").ok());
}

TEST(ServerOptionsTest, BadGraceAndMessageSizeAreNamed) {
  v1::ServerOptions options = WithServerDefaults(v1::ServerOptions());
  options.set_shutdown_grace_s(-1);
  EXPECT_THAT(ValidateServerOptions(options, "server").message(), HasSubstr("shutdown_grace_s"));
  options = WithServerDefaults(v1::ServerOptions());
  options.set_max_message_bytes(10);
  EXPECT_THAT(ValidateServerOptions(options, "server").message(), HasSubstr("max_message_bytes"));
  options = WithServerDefaults(v1::ServerOptions());
  options.set_metrics_address("nowhere");
  EXPECT_THAT(ValidateServerOptions(options, "server").message(), HasSubstr("metrics_address"));
}

// Until 2026-12-25 any positive keepalive passed: 1e12 s wrapped round in the int milliseconds gRPC takes and
// the server pinged its clients about 900 times a second; 0.0001 s became 0 ms and killed every stream.
TEST(ServerOptionsTest, KeepalivesOutsideTheirRangesAreNamed) {
  for (const double time_s : {1e12, std::numeric_limits<double>::infinity(), 0.0001, 0.0,
                              std::numeric_limits<double>::quiet_NaN()}) {
    v1::ServerOptions options = WithServerDefaults(v1::ServerOptions());
    options.set_keepalive_time_s(time_s);
    const absl::Status status = ValidateServerOptions(options, "server");
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << time_s;
    EXPECT_THAT(status.message(), HasSubstr("server.keepalive_time_s")) << time_s;
  }
  for (const double timeout_s : {1e12, 0.0001, -1.0}) {
    v1::ServerOptions options = WithServerDefaults(v1::ServerOptions());
    options.set_keepalive_timeout_s(timeout_s);
    EXPECT_THAT(ValidateServerOptions(options, "server").message(), HasSubstr("server.keepalive_timeout_s"))
        << timeout_s;
  }
  v1::ServerOptions edges = WithServerDefaults(v1::ServerOptions());
  edges.set_keepalive_time_s(86400);
  edges.set_keepalive_timeout_s(0.1);
  EXPECT_TRUE(ValidateServerOptions(edges, "server").ok());
}

}  // namespace
}  // namespace rackscan
