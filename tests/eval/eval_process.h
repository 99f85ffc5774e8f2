#ifndef RACKSCAN_TESTS_EVAL_EVAL_PROCESS_H_
#define RACKSCAN_TESTS_EVAL_EVAL_PROCESS_H_

// Runs build/bin/rackscan-eval as a process, for the tests of the evaluation subcommands' command-line
// contract. The binary is found through RACKSCAN_BIN_DIR, which ctest sets.

#include <string>

namespace rackscan::eval {

struct EvalProcessResult {
  int exit_code = -1;  // -1 when RACKSCAN_BIN_DIR is unset, the process could not start or did not exit
  std::string output;  // stdout, followed by stderr when asked for
};

// `rackscan-eval SUBCOMMAND ARGUMENTS`; ARGUMENTS is passed to the shell as written.
EvalProcessResult RunEvalProcess(const std::string& subcommand, const std::string& arguments, bool with_stderr);

// The last non-empty line of `output` (where the subcommands print their JSON), or "" when there is none.
std::string LastLine(const std::string& output);

}  // namespace rackscan::eval

#endif  // RACKSCAN_TESTS_EVAL_EVAL_PROCESS_H_
