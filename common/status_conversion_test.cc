#include "common/status_conversion.h"

#include <gtest/gtest.h>

namespace rackscan {
namespace {

TEST(StatusConversionTest, KeepsCodeAndMessageBothWays) {
  const absl::Status cases[] = {
      absl::InvalidArgumentError("cloud point 3 has a NaN coordinate"), absl::NotFoundError("no session s1"),
      absl::FailedPreconditionError("session ended"), absl::UnavailableError("sensing down"),
      absl::DeadlineExceededError("too slow"), absl::ResourceExhaustedError("queue full")};
  for (const absl::Status& status : cases) {
    const grpc::Status grpc_status = ToGrpcStatus(status);
    EXPECT_EQ(static_cast<int>(grpc_status.error_code()), static_cast<int>(status.code()));
    EXPECT_EQ(grpc_status.error_message(), status.message());
    EXPECT_EQ(FromGrpcStatus(grpc_status), status);
  }
}

TEST(StatusConversionTest, ALongMessageIsShortenedWithinUtf8AndKeepsItsCode) {
  const std::string bad_value = std::string(2047, 'x') + "\xC3\xA9" + std::string(9000, 'y');  // an "e acute" at 2047
  const grpc::Status status = ToGrpcStatus(absl::InvalidArgumentError(bad_value));
  EXPECT_EQ(status.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_EQ(status.error_message(), std::string(2047, 'x') + "... (9002 more bytes)");
}

TEST(StatusConversionTest, OkStaysOk) {
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK).ok());
}

}  // namespace
}  // namespace rackscan

namespace rackscan {
namespace {

TEST(StatusConversionTest, NamesCodesCanonically) {
  EXPECT_EQ(GrpcCodeName(grpc::INVALID_ARGUMENT), "INVALID_ARGUMENT");
  EXPECT_EQ(GrpcCodeName(grpc::OK), "OK");
  EXPECT_EQ(GrpcCodeName(grpc::UNAVAILABLE), "UNAVAILABLE");
}

}  // namespace
}  // namespace rackscan
