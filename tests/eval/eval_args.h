#ifndef RACKSCAN_TESTS_EVAL_EVAL_ARGS_H_
#define RACKSCAN_TESTS_EVAL_EVAL_ARGS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace rackscan::eval {

// The flags of one subcommand: `--name value`, `--name=value`, or a bare `--name` (a boolean true).
// Each getter marks its flag as known; Finish() then rejects flags nobody asked for, so a typo such as
// `--sead 3` fails loudly instead of silently using the default.
class EvalArgs {
 public:
  // Parses argv[first..argc). Returns INVALID_ARGUMENT for positional arguments.
  static absl::StatusOr<EvalArgs> Parse(int argc, const char* const* argv, int first);

  std::string GetString(const std::string& name, const std::string& default_value) const;
  // The value, or INVALID_ARGUMENT naming the flag when it does not parse.
  absl::StatusOr<int64_t> GetInt(const std::string& name, int64_t default_value) const;
  absl::StatusOr<double> GetDouble(const std::string& name, double default_value) const;
  // A random seed: a whole number >= 0 (it becomes a uint64_t), or INVALID_ARGUMENT naming the flag.
  absl::StatusOr<int64_t> GetSeed(const std::string& name, int64_t default_value) const;
  // True for a bare `--name` and for the values true / 1, false for false / 0 and when absent. Any other
  // value (as in `--details 41`, where 41 was meant for another flag) is remembered and Finish() rejects it.
  bool GetBool(const std::string& name) const;
  bool Has(const std::string& name) const;

  // INVALID_ARGUMENT listing every flag given that no getter asked for, and every boolean flag given a value
  // that is no boolean.
  absl::Status Finish() const;

 private:
  std::map<std::string, std::string> values_;
  mutable std::set<std::string> asked_;
  mutable std::set<std::string> bad_booleans_;
};

}  // namespace rackscan::eval

#endif  // RACKSCAN_TESTS_EVAL_EVAL_ARGS_H_
