#include "tests/eval/eval_process.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace rackscan::eval {

EvalProcessResult RunEvalProcess(const std::string& subcommand, const std::string& arguments, bool with_stderr) {
  EvalProcessResult result;
  const char* bin_dir = std::getenv("RACKSCAN_BIN_DIR");
  if (bin_dir == nullptr) return result;
  const std::string command = std::string("'") + bin_dir + "/rackscan-eval' " + subcommand + " " + arguments +
                              (with_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  char buffer[4096];
  size_t read = 0;
  while ((read = fread(buffer, 1, sizeof(buffer), pipe)) > 0) result.output.append(buffer, read);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string LastLine(const std::string& output) {
  const size_t end = output.find_last_not_of('\n');
  if (end == std::string::npos) return "";
  const size_t newline = output.rfind('\n', end);
  const size_t begin = newline == std::string::npos ? 0 : newline + 1;
  return output.substr(begin, end + 1 - begin);
}

}  // namespace rackscan::eval
