#ifndef RACKSCAN_COMMON_STATUS_CONVERSION_H_
#define RACKSCAN_COMMON_STATUS_CONVERSION_H_

// The one place where absl::Status (inside the code) and grpc::Status (at the edge) meet. The canonical codes
// are the same numbers in both; the message is kept as it is, except that ToGrpcStatus shortens one longer
// than kMaxGrpcStatusMessageBytes: a message quoting a long bad value used to overflow gRPC's 8 KiB of
// metadata, and the caller got RESOURCE_EXHAUSTED about metadata instead of the error (found in review).

#include <string>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace rackscan {

inline constexpr size_t kMaxGrpcStatusMessageBytes = 2048;

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

// The canonical name of a code, e.g. "INVALID_ARGUMENT", for logs, metrics labels and messages.
std::string GrpcCodeName(grpc::StatusCode code);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_STATUS_CONVERSION_H_
