#ifndef RACKSCAN_TESTS_EVAL_EVAL_REGISTRY_H_
#define RACKSCAN_TESTS_EVAL_EVAL_REGISTRY_H_

// The subcommands of build/bin/rackscan-eval. Each area registers its subcommand from its own source file
// (built with rackscan_add_eval) with RACKSCAN_EVAL_SUBCOMMAND; the main dispatches on the first argument.
//
// The contract of every subcommand (../shared/docs/EVAL.md): progress and logs go to stderr; with --json the
// last line on stdout is one JSON object; a seeded subcommand echoes its `seed`; a subcommand that cannot
// run returns non-zero with a message rather than printing zeros.

#include <functional>
#include <map>
#include <string>

#include "tests/eval/eval_args.h"

namespace rackscan::eval {

// Runs a subcommand and returns the process exit code.
using SubcommandFn = std::function<int(const EvalArgs& args)>;

struct Subcommand {
  std::string summary;  // One line for `rackscan-eval --help`.
  SubcommandFn run;
};

std::map<std::string, Subcommand>& Registry();

// Registers at static-initialization time; returns true so it can initialize a namespace-scope constant.
bool RegisterSubcommand(const std::string& name, const std::string& summary, SubcommandFn run);

}  // namespace rackscan::eval

#define RACKSCAN_EVAL_CONCAT_INNER(a, b) a##b
#define RACKSCAN_EVAL_CONCAT(a, b) RACKSCAN_EVAL_CONCAT_INNER(a, b)
// RACKSCAN_EVAL_SUBCOMMAND("sim", "one-line summary", RunSimEval);
#define RACKSCAN_EVAL_SUBCOMMAND(name, summary, fn)                                              \
  static const bool RACKSCAN_EVAL_CONCAT(rackscan_eval_registered_, __LINE__) [[maybe_unused]] = \
      ::rackscan::eval::RegisterSubcommand(name, summary, fn)

#endif  // RACKSCAN_TESTS_EVAL_EVAL_REGISTRY_H_
