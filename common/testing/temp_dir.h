#ifndef RACKSCAN_COMMON_TESTING_TEMP_DIR_H_
#define RACKSCAN_COMMON_TESTING_TEMP_DIR_H_

// A directory of its own for the files a unit test writes, so that tests running at the same time never share
// a file and none is left behind. (Integration tests keep their servers' files after a failure:
// tests/integration/test_process.h, MakeTempDir.)

#include <stdlib.h>

#include <filesystem>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

namespace rackscan::testing {

// A new, empty directory PREFIX-XXXXXX under ::testing::TempDir() ($TEST_TMPDIR, which ctest sets, else /tmp),
// removed with everything in it when the object is destroyed, also when the test returned early from a failed
// ASSERT. When it cannot be made the test fails, and path() names a directory that does not exist, so the
// test's writes fail too instead of landing elsewhere.
class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& prefix) {
    std::string pattern = ::testing::TempDir();
    if (!pattern.empty() && pattern.back() != '/') pattern += '/';
    pattern += prefix + "-XXXXXX";
    made_ = mkdtemp(pattern.data()) != nullptr;
    if (!made_) ADD_FAILURE() << "cannot make a temporary directory " << pattern;
    path_ = pattern;
  }
  ~ScopedTempDir() {
    if (!made_) return;
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  // The directory, without a trailing '/'.
  const std::string& path() const { return path_; }
  // path()/name.
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
  bool made_ = false;
};

}  // namespace rackscan::testing

#endif  // RACKSCAN_COMMON_TESTING_TEMP_DIR_H_
