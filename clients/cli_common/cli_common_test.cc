#include "clients/cli_common/cli_common.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rackscan::cli {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(ParseArgsTest, StopsAtTheSubcommandAndKeepsTheRest) {
  auto parsed = ParseArgs({"--address", "h:1", "--json", "counts", "--session", "s"}, {"address"}, {"json"}, true);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->Get("address"), "h:1");
  EXPECT_TRUE(parsed->Has("json"));
  EXPECT_THAT(parsed->positionals, ElementsAre("counts", "--session", "s"));
}

TEST(ParseArgsTest, AcceptsInlineValuesAndRepeatedFlags) {
  auto parsed = ParseArgs({"--vehicle=agv-1", "--vehicle", "agv-2", "extra"}, {"vehicle"}, {}, false);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_THAT(parsed->GetAll("vehicle"), ElementsAre("agv-1", "agv-2"));
  EXPECT_EQ(parsed->Get("vehicle"), "agv-2");
  EXPECT_THAT(parsed->positionals, ElementsAre("extra"));
}

TEST(ParseArgsTest, RejectsUnknownFlagsMissingValuesAndValuedBooleans) {
  EXPECT_THAT(ParseArgs({"--nope"}, {"address"}, {}, false).status().message(), HasSubstr("--nope"));
  EXPECT_THAT(ParseArgs({"--address"}, {"address"}, {}, false).status().message(), HasSubstr("needs a value"));
  EXPECT_THAT(ParseArgs({"--json=1"}, {}, {"json"}, false).status().message(), HasSubstr("takes no value"));
}

TEST(ParsePositiveSecondsTest, RejectsZeroNegativeNanAndText) {
  EXPECT_DOUBLE_EQ(*ParsePositiveSeconds("deadline_s", "2.5"), 2.5);
  EXPECT_FALSE(ParsePositiveSeconds("deadline_s", "0").ok());
  EXPECT_FALSE(ParsePositiveSeconds("deadline_s", "-1").ok());
  EXPECT_FALSE(ParsePositiveSeconds("deadline_s", "nan").ok());
  EXPECT_FALSE(ParsePositiveSeconds("deadline_s", "soon").ok());
  // Until 2026-12-25 any finite value passed, and 1e10 s overflowed DeadlineIn into the past.
  EXPECT_TRUE(ParsePositiveSeconds("interval_s", "1e6").ok());
  EXPECT_THAT(ParsePositiveSeconds("interval_s", "1e10").status().message(), HasSubstr("--interval_s"));
}

TEST(DeadlineInTest, IsNeverInThePast) {
  const auto now = std::chrono::system_clock::now();
  EXPECT_GT(DeadlineIn(1e10), now + std::chrono::hours(24));
  EXPECT_GE(DeadlineIn(-5), now);
}

TEST(ExitCodeForTest, MapsStatusCodesToTheDocumentedExitCodes) {
  EXPECT_EQ(ExitCodeFor(grpc::Status::OK), kExitOk);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::UNAVAILABLE, "")), kExitUnavailable);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::DEADLINE_EXCEEDED, "")), kExitUnavailable);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::NOT_FOUND, "")), kExitNotFound);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::INVALID_ARGUMENT, "")), kExitInvalid);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::FAILED_PRECONDITION, "")), kExitInvalid);
  EXPECT_EQ(ExitCodeFor(grpc::Status(grpc::INTERNAL, "")), kExitOther);
}

TEST(DescribeRpcErrorTest, NamesTheServiceAddressAndBinaryWhenUnreachable) {
  const Endpoint navigation{"navigation", "127.0.0.1:50054", "rackscan-navigation"};
  EXPECT_THAT(DescribeRpcError(navigation, grpc::Status(grpc::UNAVAILABLE, "connection refused")),
              HasSubstr("navigation at 127.0.0.1:50054 is not reachable; is rackscan-navigation running?"));
  EXPECT_THAT(DescribeRpcError(navigation, grpc::Status(grpc::NOT_FOUND, "no vehicle agv-9")),
              HasSubstr("NOT_FOUND: no vehicle agv-9"));
}

TEST(FormatTableTest, AlignsColumnsUnderTheHeader) {
  EXPECT_EQ(FormatTable({"key", "count"}, {{"A-01", "3"}, {"B", "12"}}),
            "key   count\n----  -----\nA-01  3\nB     12\n");
}

TEST(FormatUnixSecondsTest, PrintsRfc3339Utc) {
  EXPECT_EQ(FormatUnixSeconds(0), "");
  EXPECT_EQ(FormatUnixSeconds(86400), "1970-01-02T00:00:00Z");
}

}  // namespace
}  // namespace rackscan::cli
