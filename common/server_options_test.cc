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

}  // namespace
}  // namespace rackscan
