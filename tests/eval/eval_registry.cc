#include "tests/eval/eval_registry.h"

namespace rackscan::eval {

std::map<std::string, Subcommand>& Registry() {
  static auto* registry = new std::map<std::string, Subcommand>();
  return *registry;
}

bool RegisterSubcommand(const std::string& name, const std::string& summary, SubcommandFn run) {
  Registry()[name] = Subcommand{summary, std::move(run)};
  return true;
}

}  // namespace rackscan::eval
