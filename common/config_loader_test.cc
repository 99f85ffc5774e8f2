#include "common/config_loader.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/testing/temp_dir.h"
#include "rackscan/v1/service_options.pb.h"

namespace rackscan {
namespace {

using ::testing::HasSubstr;

TEST(ConfigLoaderTest, ParsesAValidFile) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status =
      ParseTextOptions("server { listen_address: \"127.0.0.1:0\" shutdown_grace_s: 2.5 }", "test.pbtxt", &options);
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_EQ(options.server().listen_address(), "127.0.0.1:0");
  EXPECT_DOUBLE_EQ(options.server().shutdown_grace_s(), 2.5);
}

TEST(ConfigLoaderTest, NamesAnUnknownFieldWithItsLine) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status =
      ParseTextOptions("server {\n  listen_adress: \"127.0.0.1:0\"\n}\n", "svc.pbtxt", &options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("listen_adress"));
  EXPECT_THAT(status.message(), HasSubstr("svc.pbtxt:2"));
}

TEST(ConfigLoaderTest, NamesAFieldWithAValueOfTheWrongType) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status = ParseTextOptions("server { max_message_bytes: \"lots\" }", "svc.pbtxt", &options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("server.max_message_bytes"));
}

TEST(ConfigLoaderTest, NamesTheNestedPathOfABadValueOnALaterLine) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status = ParseTextOptions(
      "# a comment with { braces }\nserver {\n  listen_address: \"a{b}\"\n  shutdown_grace_s: fast\n}\n", "svc.pbtxt",
      &options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("svc.pbtxt:4"));
  EXPECT_THAT(status.message(), HasSubstr("field 'server.shutdown_grace_s'"));
}

TEST(ConfigLoaderTest, MissingFileIsNotFound) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status = LoadTextOptionsFile("/nonexistent/rackscan.pbtxt", &options);
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(status.message(), HasSubstr("/nonexistent/rackscan.pbtxt"));
}

// Until 2026-12-25 a directory given as the options file read as empty text, and the service started on
// its defaults.
TEST(ConfigLoaderTest, ADirectoryIsNoOptionsFile) {
  v1::BootstrapTestServerOptions options;
  const absl::Status status = LoadTextOptionsFile(::testing::TempDir(), &options);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("not a regular file"));
}

TEST(ConfigLoaderTest, LoadsFromDisk) {
  const rackscan::testing::ScopedTempDir dir("config_loader_test");
  const std::string path = dir.File("config_loader_test.pbtxt");
  std::ofstream(path) << "server { ports_file: \"/tmp/p\" }\n";
  const auto options = LoadTextOptions<v1::BootstrapTestServerOptions>(path);
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->server().ports_file(), "/tmp/p");
}

}  // namespace
}  // namespace rackscan
