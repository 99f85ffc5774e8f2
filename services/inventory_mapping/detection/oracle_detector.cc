#include "services/inventory_mapping/detection/oracle_detector.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace rackscan::detection {
namespace {

constexpr float kMinConfidence = 0.01f;
// False positives are boxes between these sizes (pixels), the range of boxes seen on racks.
constexpr double kFalsePositiveMinSidePx = 20.0;
constexpr double kFalsePositiveMaxSidePx = 160.0;

}  // namespace

absl::StatusOr<OracleOptions> ParseOracleSpec(const std::string& spec) {
  OracleOptions options;
  if (spec == "oracle") return options;
  if (spec.rfind("oracle:", 0) != 0) return absl::InvalidArgumentError(absl::StrCat("'", spec, "' is not an oracle spec"));
  for (absl::string_view pair : absl::StrSplit(spec.substr(7), ',', absl::SkipEmpty())) {
    const std::vector<std::string> key_value = absl::StrSplit(pair, '=');
    double value = 0;
    if (key_value.size() != 2 || !absl::SimpleAtod(key_value[1], &value) || !std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat("oracle option '", pair, "' must be key=number"));
    }
    const std::string& key = key_value[0];
    const bool is_fraction = key == "miss" || key == "min_visible" || key == "conf";
    if ((is_fraction && (value < 0 || value > 1)) || value < 0) {
      return absl::InvalidArgumentError(absl::StrCat("oracle option ", key, "=", value, " is out of range"));
    }
    if (key == "miss") options.miss_rate = value;
    else if (key == "fp") options.false_positives_per_frame = value;
    else if (key == "jitter") options.jitter_px = value;
    else if (key == "conf") options.confidence_mean = value;
    else if (key == "conf_sd") options.confidence_stddev = value;
    else if (key == "min_visible") options.min_visible_fraction = value;
    else if (key == "seed") options.seed = static_cast<uint64_t>(value);
    else return absl::InvalidArgumentError(
        absl::StrCat("unknown oracle option '", key, "' (known: miss, fp, jitter, conf, conf_sd, min_visible, seed)"));
  }
  return options;
}

OracleDetector::OracleDetector(OracleOptions options) : options_(options), random_(options.seed) {}

std::vector<Detection> OracleDetector::Detect(const std::vector<TruthBox>& truth, int image_width, int image_height) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> jitter(0.0, options_.jitter_px);
  std::normal_distribution<double> confidence(options_.confidence_mean, options_.confidence_stddev);
  auto draw_confidence = [&] {
    return static_cast<float>(std::clamp(confidence(random_), static_cast<double>(kMinConfidence), 1.0));
  };
  std::vector<Detection> detections;
  for (const TruthBox& t : truth) {
    const double draw = unit(random_);
    if (t.visible_fraction < options_.min_visible_fraction || draw < options_.miss_rate) continue;
    Detection d = t.box;
    d.x_min = static_cast<float>(std::clamp(d.x_min + jitter(random_), 0.0, image_width - 1.0));
    d.y_min = static_cast<float>(std::clamp(d.y_min + jitter(random_), 0.0, image_height - 1.0));
    d.x_max = static_cast<float>(std::clamp(d.x_max + jitter(random_), d.x_min + 1.0, static_cast<double>(image_width)));
    d.y_max = static_cast<float>(std::clamp(d.y_max + jitter(random_), d.y_min + 1.0, static_cast<double>(image_height)));
    d.confidence = draw_confidence();
    detections.push_back(d);
  }
  // Poisson-like count of false positives: whole part plus a Bernoulli draw for the fraction.
  int false_positives = static_cast<int>(options_.false_positives_per_frame);
  if (unit(random_) < options_.false_positives_per_frame - false_positives) ++false_positives;
  std::uniform_real_distribution<double> side(kFalsePositiveMinSidePx, kFalsePositiveMaxSidePx);
  for (int i = 0; i < false_positives; ++i) {
    const double w = side(random_);
    const double h = side(random_);
    Detection d;
    d.x_min = static_cast<float>(unit(random_) * std::max(1.0, image_width - w));
    d.y_min = static_cast<float>(unit(random_) * std::max(1.0, image_height - h));
    d.x_max = static_cast<float>(d.x_min + w);
    d.y_max = static_cast<float>(d.y_min + h);
    d.confidence = draw_confidence();
    detections.push_back(d);
  }
  std::sort(detections.begin(), detections.end(),
            [](const Detection& a, const Detection& b) { return a.confidence > b.confidence; });
  return detections;
}

}  // namespace rackscan::detection
