#ifndef RACKSCAN_COMMON_STATUS_CONVERSION_H_
#define RACKSCAN_COMMON_STATUS_CONVERSION_H_

// The one place where absl::Status (inside the code) and grpc::Status (at the edge) meet. The canonical codes
// are the same numbers in both; the message is kept as it is.

#include <string>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace rackscan {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

// The canonical name of a code, e.g. "INVALID_ARGUMENT", for logs, metrics labels and messages.
std::string GrpcCodeName(grpc::StatusCode code);

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_STATUS_CONVERSION_H_
