#include "services/sensing/frame_log.h"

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
