// rackscan-eval SUBCOMMAND [--flags] [--json]: the one evaluation tool (docs/EVAL.md).

#include <iostream>
#include <string>

#include "common/logging.h"
#include "tests/eval/eval_args.h"
#include "tests/eval/eval_registry.h"

namespace {

void PrintUsage(std::ostream& out) {
  out << "usage: rackscan-eval SUBCOMMAND [--flag value ...] [--json]\n\nsubcommands:\n";
  for (const auto& [name, subcommand] : rackscan::eval::Registry()) {
    out << "  " << name << "  " << subcommand.summary << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    PrintUsage(argc < 2 ? std::cerr : std::cout);
    return argc < 2 ? 2 : 0;
  }
  const auto& registry = rackscan::eval::Registry();
  const auto it = registry.find(argv[1]);
  if (it == registry.end()) {
    std::cerr << "rackscan-eval: unknown subcommand '" << argv[1] << "'\n";
    PrintUsage(std::cerr);
    return 2;
  }
  // Every subcommand logs to stderr, warnings and up: stdout is the results' alone (EVAL.md). Until 2026-12-25
  // only some subcommands set this up, and a library warning in `explore` went to stdout (found in review).
  rackscan::InitLogging(std::string(argv[1]) + "-eval", "warn");
  auto args = rackscan::eval::EvalArgs::Parse(argc, argv, 2);
  if (!args.ok()) {
    std::cerr << "rackscan-eval " << argv[1] << ": " << args.status().message() << "\n";
    return 2;
  }
  return it->second.run(*args);
}
