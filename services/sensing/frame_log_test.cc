#include "services/sensing/frame_log.h"

#include <cstdio>
#include <fstream>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "services/sensing/test_frames.h"

namespace rackscan::sensing {
namespace {

std::string TempPath(const std::string& name) { return ::testing::TempDir() + "/" + name; }

TEST(FrameLogTest, RoundTripsFramesExactly) {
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
TEST(FrameLogTest, ARecordingIsAppendedToAcrossRestartsAndHasOneWriter) {
  const std::string path = TempPath("recording.rscnlog");
  std::remove(path.c_str());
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

TEST(FrameLogTest, TornLastRecordIsDataLossAfterTheGoodOnes) {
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

TEST(FrameLogTest, RefusesAForeignFile) {
  const std::string path = TempPath("foreign.txt");
  std::ofstream(path) << "hello, not a log";
  EXPECT_EQ(FrameLogReader::Open(path).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FrameLogReader::Open(TempPath("missing.rscnlog")).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace rackscan::sensing
