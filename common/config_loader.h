#ifndef RACKSCAN_COMMON_CONFIG_LOADER_H_
#define RACKSCAN_COMMON_CONFIG_LOADER_H_

// Typed options: every service reads its options message from a text-format proto file. A parse error names
// the file, line, column and the field protobuf complained about; semantic checks (ranges, addresses) are done
// by the service's own Validate function, which names the field by its path, e.g. "server.listen_address".

#include <string>

#include <google/protobuf/message.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace rackscan {

// Parses `text` into `message` (cleared first). `source_name` is used in errors, e.g. the file path.
absl::Status ParseTextOptions(const std::string& text, const std::string& source_name, google::protobuf::Message* message);

// Reads and parses a text-format file. NOT_FOUND when the file cannot be read.
absl::Status LoadTextOptionsFile(const std::string& path, google::protobuf::Message* message);

template <typename OptionsProto>
absl::StatusOr<OptionsProto> LoadTextOptions(const std::string& path) {
  OptionsProto options;
  absl::Status status = LoadTextOptionsFile(path, &options);
  if (!status.ok()) return status;
  return options;
}

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_CONFIG_LOADER_H_
