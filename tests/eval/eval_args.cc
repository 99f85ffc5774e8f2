#include "tests/eval/eval_args.h"

#include <cstdlib>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace rackscan::eval {

absl::StatusOr<EvalArgs> EvalArgs::Parse(int argc, const char* const* argv, int first) {
  EvalArgs args;
  for (int i = first; i < argc; ++i) {
    std::string token = argv[i];
    if (token.rfind("--", 0) != 0 || token.size() == 2) {
      return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", token, "': flags are --name value"));
    }
    token = token.substr(2);
    const size_t equals = token.find('=');
    if (equals != std::string::npos) {
      args.values_[token.substr(0, equals)] = token.substr(equals + 1);
    } else if (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) {
      args.values_[token] = argv[++i];
    } else {
      args.values_[token] = "true";
    }
  }
  return args;
}

std::string EvalArgs::GetString(const std::string& name, const std::string& default_value) const {
  asked_.insert(name);
  const auto it = values_.find(name);
  return it == values_.end() ? default_value : it->second;
}

absl::StatusOr<int64_t> EvalArgs::GetInt(const std::string& name, int64_t default_value) const {
  asked_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) return default_value;
  int64_t value = 0;
  if (!absl::SimpleAtoi(it->second, &value)) {
    return absl::InvalidArgumentError(absl::StrCat("--", name, " must be a whole number, got '", it->second, "'"));
  }
  return value;
}

absl::StatusOr<double> EvalArgs::GetDouble(const std::string& name, double default_value) const {
  asked_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) return default_value;
  double value = 0;
  if (!absl::SimpleAtod(it->second, &value)) {
    return absl::InvalidArgumentError(absl::StrCat("--", name, " must be a number, got '", it->second, "'"));
  }
  return value;
}

absl::StatusOr<int64_t> EvalArgs::GetSeed(const std::string& name, int64_t default_value) const {
  const absl::StatusOr<int64_t> value = GetInt(name, default_value);
  if (value.ok() && *value < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--", name, " must be a whole number >= 0, got ", *value));
  }
  return value;
}

bool EvalArgs::GetBool(const std::string& name) const {
  asked_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) return false;
  if (it->second == "true" || it->second == "1") return true;
  if (it->second != "false" && it->second != "0") bad_booleans_.insert(name);
  return false;
}

bool EvalArgs::Has(const std::string& name) const { return values_.count(name) > 0; }

absl::Status EvalArgs::Finish() const {
  std::vector<std::string> unknown;
  for (const auto& [name, value] : values_) {
    if (asked_.count(name) == 0) unknown.push_back("--" + name);
  }
  std::vector<std::string> problems;
  if (!unknown.empty()) problems.push_back(absl::StrCat("unknown flag(s): ", absl::StrJoin(unknown, ", ")));
  for (const std::string& name : bad_booleans_) {
    problems.push_back(absl::StrCat("--", name, " is a switch and takes no value (or true / false), got '",
                                    values_.at(name), "'"));
  }
  if (problems.empty()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrJoin(problems, "; "));
}

}  // namespace rackscan::eval
