#ifndef RACKSCAN_TESTS_INTEGRATION_TEST_PROCESS_H_
#define RACKSCAN_TESTS_INTEGRATION_TEST_PROCESS_H_

// Starts real binaries for integration tests and finds their ephemeral loopback ports through the ports file
// every ServerBootstrap writes ("grpc=127.0.0.1:PORT metrics=127.0.0.1:PORT").

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace rackscan::testing {

// build/bin/NAME, from RACKSCAN_BIN_DIR (set by ctest).
std::string BinaryPath(const std::string& name);
// A fresh, empty directory under the test's temp dir ($TEST_TMPDIR or /tmp). Removed when the test program
// passes; kept, and named on stderr, when it fails.
std::string MakeTempDir(const std::string& prefix);

struct ServerPorts {
  std::string grpc_address;
  std::string metrics_address;
};

class ChildProcess {
 public:
  // Starts `binary` with `args`; stdout and stderr go to `log_path` (appended) when given.
  static absl::StatusOr<ChildProcess> Start(const std::string& binary, const std::vector<std::string>& args,
                                            const std::string& log_path = "");
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  // Kills the process (SIGKILL) if it is still running.
  ~ChildProcess();

  pid_t pid() const { return pid_; }
  void Signal(int signal) const;
  // The exit code once the process exits within `timeout`; 128 + signal when killed by one; nullopt on timeout.
  std::optional<int> WaitForExit(std::chrono::milliseconds timeout);
  bool running();

 private:
  explicit ChildProcess(pid_t pid) : pid_(pid) {}
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
};

// Waits for a ports file to appear and parses it; DEADLINE_EXCEEDED after `timeout`.
absl::StatusOr<ServerPorts> WaitForPortsFile(const std::string& path, std::chrono::milliseconds timeout);

// Runs a command to completion and returns its exit code (128 + signal when killed).
int RunCommand(const std::string& binary, const std::vector<std::string>& args, std::string* output = nullptr);

}  // namespace rackscan::testing

#endif  // RACKSCAN_TESTS_INTEGRATION_TEST_PROCESS_H_
