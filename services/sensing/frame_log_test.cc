#include "services/sensing/frame_log.h"

#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "common/testing/temp_dir.h"
#include "services/sensing/test_frames.h"

namespace rackscan::sensing {
namespace {

using ::testing::HasSubstr;

// Each test writes its logs in a directory of its own, removed when the test ends.
class FrameLogTest : public ::testing::Test {
 protected:
  std::string TempPath(const std::string& name) const { return dir_.File(name); }

 private:
  const rackscan::testing::ScopedTempDir dir_{"frame_log_test"};
};

TEST_F(FrameLogTest, RoundTripsFramesExactly) {
  const std::string path = TempPath("roundtrip.rscnlog");
  std::vector<v1::Frame> frames;
  {
    auto writer = FrameLogWriter::Create(path);
    ASSERT_TRUE(writer.ok());
    for (int i = 0; i < 5; ++i) {
      TestFrameSpec spec;
      spec.sequence = i;
      spec.stamp_ns = 100 + i;
      spec.seed = i;
      frames.push_back(MakeTestFrame(spec));
      ASSERT_TRUE(writer->Append(frames.back()).ok());
    }
    ASSERT_TRUE(writer->Flush().ok());
  }
  auto reader = FrameLogReader::Open(path);
  ASSERT_TRUE(reader.ok());
  for (const v1::Frame& expected : frames) {
    auto frame = reader->Next();
    ASSERT_TRUE(frame.ok());
    ASSERT_TRUE(frame->has_value());
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(**frame, expected));
  }
  auto end = reader->Next();
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value());
}

int CountFrames(const std::string& path) {
  auto reader = FrameLogReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.status();
  int frames = 0;
  while (true) {
    auto frame = reader->Next();
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok() || !frame->has_value()) return frames;
    ++frames;
  }
}

// A recording goes on across restarts: reopening appends, a torn tail left by a crash is cut first, a second
// writer of the file is refused while the first lives, and a file that is no frame log is left untouched.
// Until 2026-12-25 every start of sensing with record_path truncated the recording.
TEST_F(FrameLogTest, ARecordingIsAppendedToAcrossRestartsAndHasOneWriter) {
  const std::string path = TempPath("recording.rscnlog");
  {
    auto writer = FrameLogWriter::OpenForAppend(path);
    ASSERT_TRUE(writer.ok()) << writer.status();
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
    ASSERT_TRUE(writer->Flush().ok());
    auto second = FrameLogWriter::OpenForAppend(path);
    EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition) << second.status();
    EXPECT_EQ(FrameLogWriter::Create(path).status().code(), absl::StatusCode::kFailedPrecondition);
  }
  EXPECT_EQ(CountFrames(path), 2);
  {
    std::ofstream torn(path, std::ios::binary | std::ios::app);
    torn << std::string("\x40\x00\x00\x00half", 8);  // a record of 64 bytes cut after 4
  }
  {
    auto writer = FrameLogWriter::OpenForAppend(path);
    ASSERT_TRUE(writer.ok()) << writer.status();
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
  }
  EXPECT_EQ(CountFrames(path), 3);

  const std::string foreign = TempPath("foreign.bin");
  std::ofstream(foreign, std::ios::binary | std::ios::trunc) << "somebody else's data";
  EXPECT_EQ(FrameLogWriter::OpenForAppend(foreign).status().code(), absl::StatusCode::kFailedPrecondition);
  std::ifstream in(foreign, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()),
            "somebody else's data");
}

TEST_F(FrameLogTest, ARecordingStopsAtItsLimit) {
  const std::string path = TempPath("limited.rscnlog");
  const size_t record_bytes = 4 + MakeTestFrame({}).ByteSizeLong();
  {
    auto writer = FrameLogWriter::OpenForAppend(path, 8 + record_bytes + record_bytes / 2);
    ASSERT_TRUE(writer.ok()) << writer.status();
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
    const absl::Status full = writer->Append(MakeTestFrame({}));
    EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
    EXPECT_THAT(std::string(full.message()), HasSubstr("record_max_bytes"));
  }
  EXPECT_EQ(CountFrames(path), 1);
}

// A write that fails (here a file size limit, as a full disk or a quota would) leaves the log readable, and
// the next write after the cause is gone succeeds (until 2026-12-25 the first failure ended the recording).
TEST_F(FrameLogTest, AFailedWriteIsCutOffAndTheNextOneWorks) {
  const std::string path = TempPath("failing.rscnlog");
  auto writer = FrameLogWriter::OpenForAppend(path);
  ASSERT_TRUE(writer.ok()) << writer.status();
  ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
  const auto size_after_one = std::filesystem::file_size(path);
  rlimit original{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &original), 0);
  const auto previous_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = original;
  small.rlim_cur = size_after_one + 100;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const absl::Status failed = writer->Append(MakeTestFrame({}));
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &original), 0);
  std::signal(SIGXFSZ, previous_handler);
  EXPECT_EQ(failed.code(), absl::StatusCode::kUnavailable) << failed;
  EXPECT_EQ(std::filesystem::file_size(path), size_after_one);
  EXPECT_TRUE(writer->Append(MakeTestFrame({})).ok());
  ASSERT_TRUE(writer->Flush().ok());
  EXPECT_EQ(CountFrames(path), 2);
}

TEST_F(FrameLogTest, TornLastRecordIsDataLossAfterTheGoodOnes) {
  const std::string path = TempPath("torn.rscnlog");
  {
    auto writer = FrameLogWriter::Create(path);
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
    ASSERT_TRUE(writer->Append(MakeTestFrame({})).ok());
    ASSERT_TRUE(writer->Flush().ok());
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 10);
  auto reader = FrameLogReader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_TRUE(reader->Next().ok());
  EXPECT_EQ(reader->Next().status().code(), absl::StatusCode::kDataLoss);
}

TEST_F(FrameLogTest, RefusesAForeignFile) {
  const std::string path = TempPath("foreign.txt");
  std::ofstream(path) << "hello, not a log";
  EXPECT_EQ(FrameLogReader::Open(path).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FrameLogReader::Open(TempPath("missing.rscnlog")).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace rackscan::sensing
