#ifndef RACKSCAN_TESTS_EVAL_EVAL_JSON_H_
#define RACKSCAN_TESTS_EVAL_EVAL_JSON_H_

// JSON values of the evaluations' figures. A figure that is undefined (a ratio over nothing) is null, never a
// 0 or a 1 that reads as a score (../shared/docs/EVAL.md: no zeros printed for what could not be measured).

#include <optional>

#include <nlohmann/json.hpp>

namespace rackscan::eval {

inline nlohmann::json OrNull(const std::optional<double>& value) {
  return value.has_value() ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

// numerator / denominator, or null when the denominator is 0.
inline nlohmann::json Ratio(double numerator, double denominator) {
  return OrNull(denominator > 0.0 ? std::optional<double>(numerator / denominator) : std::nullopt);
}

}  // namespace rackscan::eval

#endif  // RACKSCAN_TESTS_EVAL_EVAL_JSON_H_
