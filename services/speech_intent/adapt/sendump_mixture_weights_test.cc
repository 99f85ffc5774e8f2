// Runs on Debian's real en-us sendump (pocketsphinx-en-us) and on small files built here.

#include "services/speech_intent/adapt/sendump_mixture_weights.h"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::speech {
namespace {

using ::testing::HasSubstr;

constexpr char kDebianSendump[] = "/usr/share/pocketsphinx/model/en-us/en-us/sendump";

std::string TempPath(const std::string& name) {
  return "/tmp/rackscan_mixw_test_" + std::to_string(getpid()) + "_" + name;
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

void PutInt32(std::string* out, int32_t v) { out->append(reinterpret_cast<const char*>(&v), 4); }

void PutString(std::string* out, const std::string& s) {
  PutInt32(out, static_cast<int32_t>(s.size() + 1));
  out->append(s);
  out->push_back('\0');
}

// A sendump of 2 streams x 3 densities x 2 senones whose bytes are chosen below.
std::string SmallSendump(const unsigned char (&q)[2][3][2], bool with_header_end = true) {
  std::string out;
  PutString(&out, "BEGIN FILE FORMAT DESCRIPTION");
  PutString(&out, "END FILE FORMAT DESCRIPTION");
  PutString(&out, "cluster_count 0");
  PutString(&out, "feature_count 2");
  if (!with_header_end) return out;
  PutInt32(&out, 0);
  PutInt32(&out, 3);  // densities
  PutInt32(&out, 2);  // senones
  for (int f = 0; f < 2; ++f)
    for (int d = 0; d < 3; ++d)
      for (int s = 0; s < 2; ++s) out.push_back(static_cast<char>(q[f][d][s]));
  return out;
}

TEST(SendumpMixtureWeightsTest, DecodesTheQuantisedLogWeightsPerSenoneAndStream) {
  // Senone 0, stream 0: bytes 0, 7, 7 -> weights 1 : 1.0001^-7168 : same, renormalised.
  const unsigned char q[2][3][2] = {{{0, 20}, {7, 0}, {7, 20}}, {{255, 3}, {0, 3}, {255, 3}}};
  const std::string path = TempPath("small.sendump");
  WriteBytes(path, SmallSendump(q));
  absl::StatusOr<MixtureWeights> m = ReadSendump(path);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->senones, 2);
  EXPECT_EQ(m->streams, 2);
  EXPECT_EQ(m->densities, 3);
  const double small = std::pow(1.0001, -7.0 * 1024);
  EXPECT_NEAR(m->At(0, 0, 0), 1.0 / (1.0 + 2.0 * small), 1e-6);
  EXPECT_NEAR(m->At(0, 0, 1), small / (1.0 + 2.0 * small), 1e-6);
  // Equal bytes give equal weights: senone 1, stream 1 is uniform.
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(m->At(1, 1, d), 1.0 / 3.0, 1e-6);
  // Senone 1, stream 0: bytes 20, 0, 20.
  const double smaller = std::pow(1.0001, -20.0 * 1024);
  EXPECT_NEAR(m->At(1, 0, 1), 1.0 / (1.0 + 2.0 * smaller), 1e-6);
  EXPECT_NEAR(m->At(1, 0, 0), smaller / (1.0 + 2.0 * smaller), 1e-6);
  unlink(path.c_str());
}

TEST(SendumpMixtureWeightsTest, ConvertsDebiansEnUsModelAndTheS3FileReadsBackWithItsChecksum) {
  absl::StatusOr<MixtureWeights> m = ReadSendump(kDebianSendump);
  ASSERT_TRUE(m.ok()) << m.status();
  // The en-us PTM model: 5126 senones, 3 streams (svspec 0-12/13-25/26-38), 128 densities per codebook.
  EXPECT_EQ(m->senones, 5126);
  EXPECT_EQ(m->streams, 3);
  EXPECT_EQ(m->densities, 128);
  for (int s : {0, 2500, 5125}) {
    for (int f = 0; f < 3; ++f) {
      double sum = 0.0;
      for (int d = 0; d < 128; ++d) sum += m->At(s, f, d);
      EXPECT_NEAR(sum, 1.0, 1e-4) << "senone " << s << " stream " << f;
    }
  }
  const std::string path = TempPath("mixture_weights");
  ASSERT_TRUE(WriteS3MixtureWeights(*m, path).ok());
  absl::StatusOr<MixtureWeights> back = ReadS3MixtureWeights(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->weights, m->weights);

  // One flipped bit in the data fails the checksum.
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(-100, std::ios::end);
  f.put('\x5a');
  f.close();
  absl::StatusOr<MixtureWeights> damaged = ReadS3MixtureWeights(path);
  ASSERT_FALSE(damaged.ok());
  EXPECT_THAT(damaged.status().message(), HasSubstr("checksum"));
  unlink(path.c_str());
}

// Debian's weights written back as a sendump: the weight bytes come out as Debian's own (the reader's row
// renormalisation moves a weight by less than one quantisation step, and rounding up undoes it), the data
// starts 4-byte aligned, and a weight outside [0, 1] is refused.
TEST(SendumpMixtureWeightsTest, WritesASendumpWhoseWeightBytesAreDebiansOwn) {
  absl::StatusOr<MixtureWeights> m = ReadSendump(kDebianSendump);
  ASSERT_TRUE(m.ok()) << m.status();
  const std::string path = TempPath("sendump");
  ASSERT_TRUE(WriteSendump(*m, path).ok());
  std::ifstream written_file(path, std::ios::binary);
  const std::string written((std::istreambuf_iterator<char>(written_file)), std::istreambuf_iterator<char>());
  std::ifstream debian_file(kDebianSendump, std::ios::binary);
  const std::string debian((std::istreambuf_iterator<char>(debian_file)), std::istreambuf_iterator<char>());
  const size_t weight_bytes = static_cast<size_t>(5126) * 3 * 128;
  ASSERT_GT(written.size(), weight_bytes);
  EXPECT_EQ((written.size() - weight_bytes) % 4, 0u) << "weights not 4-byte aligned";
  size_t equal = 0;  // counted, not compared as strings, so that a failure does not print 2 MB
  for (size_t i = 0; i < weight_bytes; ++i) {
    equal += written[written.size() - weight_bytes + i] == debian[debian.size() - weight_bytes + i];
  }
  EXPECT_EQ(equal, weight_bytes);

  absl::StatusOr<MixtureWeights> back = ReadSendump(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->weights, m->weights);

  MixtureWeights bad = *m;
  bad.weights[7] = 1.5F;
  const absl::Status refused = WriteSendump(bad, path);
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.message(), HasSubstr("not in [0, 1]"));
  unlink(path.c_str());
}

TEST(SendumpMixtureWeightsTest, RefusesFilesThatAreNotSendumpsWithTheFileNamed) {
  const std::string path = TempPath("bad.sendump");
  WriteBytes(path, "s3\nversion 1.0\nendhdr\n");
  absl::StatusOr<MixtureWeights> m = ReadSendump(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(), HasSubstr(path));

  const unsigned char q[2][3][2] = {};
  WriteBytes(path, SmallSendump(q, /*with_header_end=*/false));
  m = ReadSendump(path);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status().message(), HasSubstr("ends inside its header"));

  std::string truncated = SmallSendump(q);
  truncated.pop_back();
  WriteBytes(path, truncated);
  m = ReadSendump(path);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status().message(), HasSubstr("expected 2 streams x 3 densities x 2 senones"));

  EXPECT_EQ(ReadSendump("/nonexistent/sendump").status().code(), absl::StatusCode::kNotFound);
  unlink(path.c_str());
}

}  // namespace
}  // namespace rackscan::speech
