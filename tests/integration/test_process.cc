#include "tests/integration/test_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace rackscan::testing {
namespace {

// The directories MakeTempDir made in this test program.
std::mutex& TempDirsMutex() {
  static std::mutex* const mutex = new std::mutex;
  return *mutex;
}
std::vector<std::string>& TempDirs() {
  static std::vector<std::string>* const dirs = new std::vector<std::string>;
  return *dirs;
}

// At the end of a test program that passed, removes every directory MakeTempDir made (the servers' logs,
// databases and recordings); after a failure keeps them and says where they are.
class TempDirCleaner : public ::testing::EmptyTestEventListener {
  void OnTestProgramEnd(const ::testing::UnitTest& unit_test) override {
    std::lock_guard<std::mutex> lock(TempDirsMutex());
    for (const std::string& dir : TempDirs()) {
      if (unit_test.Passed()) {
        std::error_code ignored;
        std::filesystem::remove_all(dir, ignored);
      } else {
        std::fprintf(stderr, "kept the logs and files of the failed run in %s\n", dir.c_str());
      }
    }
  }
};

std::string TempRoot() {
  const char* base = std::getenv("TEST_TMPDIR");
  return base != nullptr ? base : "/tmp";
}

const bool kTempDirCleanerRegistered = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new TempDirCleaner);
  return true;
}();

std::vector<char*> MakeArgv(const std::string& binary, const std::vector<std::string>& args) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(binary.c_str()));
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  return argv;
}

int DecodeWaitStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

std::string BinaryPath(const std::string& name) {
  const char* dir = std::getenv("RACKSCAN_BIN_DIR");
  return absl::StrCat(dir != nullptr ? dir : "build/bin", "/", name);
}

std::string MakeTempDir(const std::string& prefix) {
  std::string templ = absl::StrCat(TempRoot(), "/", prefix, "-XXXXXX");
  char* made = mkdtemp(templ.data());
  if (made == nullptr) return std::string();
  std::lock_guard<std::mutex> lock(TempDirsMutex());
  TempDirs().push_back(made);
  return std::string(made);
}

absl::StatusOr<ChildProcess> ChildProcess::Start(const std::string& binary, const std::vector<std::string>& args,
                                                 const std::string& log_path) {
  if (access(binary.c_str(), X_OK) != 0) {
    return absl::NotFoundError(absl::StrCat("binary '", binary, "' is missing or not executable"));
  }
  std::vector<char*> argv = MakeArgv(binary, args);
  const pid_t pid = fork();
  if (pid < 0) return absl::InternalError("fork failed");
  if (pid == 0) {
    // The child starts with default signal dispositions and an empty mask.
    sigset_t empty;
    sigemptyset(&empty);
    sigprocmask(SIG_SETMASK, &empty, nullptr);
    if (!log_path.empty()) {
      const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
    }
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  return ChildProcess(pid);
}

ChildProcess::ChildProcess(ChildProcess&& other) noexcept : pid_(other.pid_), exit_code_(other.exit_code_) {
  other.pid_ = -1;
}

ChildProcess& ChildProcess::operator=(ChildProcess&& other) noexcept {
  if (this != &other) {
    this->~ChildProcess();
    pid_ = other.pid_;
    exit_code_ = other.exit_code_;
    other.pid_ = -1;
  }
  return *this;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !exit_code_.has_value()) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
}

void ChildProcess::Signal(int signal) const {
  if (pid_ > 0) kill(pid_, signal);
}

std::optional<int> ChildProcess::WaitForExit(std::chrono::milliseconds timeout) {
  if (exit_code_.has_value()) return exit_code_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    int status = 0;
    const pid_t done = waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      exit_code_ = DecodeWaitStatus(status);
      return exit_code_;
    }
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool ChildProcess::running() { return !WaitForExit(std::chrono::milliseconds(0)).has_value(); }

absl::StatusOr<ServerPorts> WaitForPortsFile(const std::string& path, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream file(path);
    std::string line;
    if (file && std::getline(file, line) && !line.empty()) {
      ServerPorts ports;
      for (absl::string_view field : absl::StrSplit(line, ' ', absl::SkipEmpty())) {
        if (absl::ConsumePrefix(&field, "grpc=")) ports.grpc_address = std::string(field);
        if (absl::ConsumePrefix(&field, "metrics=")) ports.metrics_address = std::string(field);
      }
      if (!ports.grpc_address.empty()) return ports;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return absl::DeadlineExceededError(absl::StrCat("no ports file at '", path, "' in time"));
}

int RunCommand(const std::string& binary, const std::vector<std::string>& args, std::string* output) {
  // The output goes to the caller, so the log's directory is removed at once.
  std::string dir_template = TempRoot() + "/cmd-XXXXXX";
  const char* dir = mkdtemp(dir_template.data());
  if (dir == nullptr) return -1;
  const std::string log = absl::StrCat(dir, "/out.txt");
  auto child = ChildProcess::Start(binary, args, log);
  std::optional<int> code;
  if (child.ok()) code = child->WaitForExit(std::chrono::minutes(5));
  if (output != nullptr) {
    std::ifstream file(log);
    std::stringstream text;
    text << file.rdbuf();
    *output = text.str();
  }
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
  return code.value_or(-1);
}

}  // namespace rackscan::testing
