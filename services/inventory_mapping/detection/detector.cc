#include "services/inventory_mapping/detection/detector.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "services/inventory_mapping/detection/builtin/builtin_detector.h"
#include "services/inventory_mapping/detection/yolo_detector.h"

namespace rackscan::detection {
namespace {

constexpr char kYoloBackend[] = "yolo";
constexpr char kBuiltinBackend[] = "builtin";
constexpr char kSpecForms[] = "yolo:MODEL.onnx, yolo:CFG:WEIGHTS, builtin or builtin:WEIGHTS.rsbd";

}  // namespace

std::vector<std::string> KnownDetectorBackends() { return {kYoloBackend, kBuiltinBackend}; }

absl::StatusOr<std::unique_ptr<BoxDetector>> CreateDetector(const DetectorOptions& options) {
  if (options.backend == kYoloBackend) {
    absl::StatusOr<std::unique_ptr<YoloDetector>> detector = YoloDetector::Create(options.yolo);
    if (!detector.ok()) return detector.status();
    return std::unique_ptr<BoxDetector>(std::move(*detector));
  }
  if (options.backend == kBuiltinBackend) {
    absl::StatusOr<std::unique_ptr<BuiltinDetector>> detector = BuiltinDetector::Create(options.builtin);
    if (!detector.ok()) return detector.status();
    return std::unique_ptr<BoxDetector>(std::move(*detector));
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown detector backend '", options.backend,
                                                 "'; known backends: ", absl::StrJoin(KnownDetectorBackends(), ", ")));
}

absl::StatusOr<DetectorOptions> ParseDetectorSpec(const std::string& spec) {
  const std::vector<std::string> parts = absl::StrSplit(spec, ':');
  DetectorOptions options;
  options.backend = parts[0];
  if (options.backend == kBuiltinBackend) {
    if (parts.size() == 1) return options;
    if (parts.size() == 2 && !parts[1].empty()) {
      options.builtin.weights_path = parts[1];
      return options;
    }
    return absl::InvalidArgumentError(absl::StrCat("detector '", spec, "' is not of the form ", kSpecForms));
  }
  if (options.backend != kYoloBackend) {
    return absl::InvalidArgumentError(absl::StrCat("unknown detector '", spec,
                                                   "'; known backends: ", absl::StrJoin(KnownDetectorBackends(), ", "),
                                                   " (", kSpecForms, ")"));
  }
  if (parts.size() == 2 && !parts[1].empty()) {
    options.yolo.model_path = parts[1];
    return options;
  }
  if (parts.size() == 3 && !parts[1].empty() && !parts[2].empty()) {
    options.yolo.config_path = parts[1];
    options.yolo.model_path = parts[2];
    return options;
  }
  return absl::InvalidArgumentError(absl::StrCat("detector '", spec, "' is not of the form ", kSpecForms));
}

}  // namespace rackscan::detection
