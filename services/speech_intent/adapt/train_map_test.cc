// Runs adapt/train_map.sh for real (sphinxtrain's bw and map_adapt, rackscan-sendump-to-mixw and
// rackscan-mixw-to-sendump) on the small espeak-ng set that testdata/make_testset.sh makes, and reads what it
// wrote.

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "services/speech_intent/adapt/sendump_mixture_weights.h"

namespace rackscan::speech {
namespace {

using ::testing::HasSubstr;

constexpr char kInstalledMeans[] = "/usr/share/pocketsphinx/model/en-us/en-us/means";
constexpr char kInstalledSendump[] = "/usr/share/pocketsphinx/model/en-us/en-us/sendump";

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value != nullptr ? value : fallback;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class TrainMapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rackscan_train_map_test_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    source_ = EnvOr("RACKSCAN_SOURCE_DIR", ".");
    bin_ = EnvOr("RACKSCAN_BIN_DIR", source_ + "/build/bin");
    const std::string make = "bash '" + source_ + "/services/speech_intent/testdata/make_testset.sh' --split small '" +
                             dir_ + "/data' 2>/dev/null";
    ASSERT_EQ(std::system(make.c_str()), 0) << make;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  int Train(const std::string& out) const {
    const std::string cmd = "bash '" + source_ + "/services/speech_intent/adapt/train_map.sh' --data '" + dir_ +
                            "/data' --bin '" + bin_ + "' '" + out + "' 2>'" + dir_ + "/stderr.txt'";
    return std::system(cmd.c_str());
  }

  std::string dir_, source_, bin_;
};

TEST_F(TrainMapTest, AdaptsMeansVariancesAndMixtureWeightsToTheRecordingsAndIsReproducible) {
  ASSERT_EQ(Train(dir_ + "/a"), 0);
  const std::string means = ReadFile(dir_ + "/a/means");
  const std::string installed = ReadFile(kInstalledMeans);
  ASSERT_FALSE(installed.empty());
  // The same s3 layout as the model's own file (PocketSphinx reads it through -mean), other values.
  EXPECT_EQ(means.size(), installed.size());
  EXPECT_EQ(means.substr(0, 3), "s3\n");
  EXPECT_NE(means, installed);
  EXPECT_EQ(ReadFile(dir_ + "/a/variances").size(), ReadFile("/usr/share/pocketsphinx/model/en-us/en-us/variances").size());
  EXPECT_THAT(ReadFile(dir_ + "/a/adaptation.txt"), HasSubstr("22 utterances"));
  // The adapted mixture weights, as PocketSphinx loads them: the model's dimensions, rows summing to 1, and
  // not the installed weights.
  absl::StatusOr<MixtureWeights> adapted = ReadSendump(dir_ + "/a/sendump");
  ASSERT_TRUE(adapted.ok()) << adapted.status();
  absl::StatusOr<MixtureWeights> installed_weights = ReadSendump(kInstalledSendump);
  ASSERT_TRUE(installed_weights.ok()) << installed_weights.status();
  EXPECT_EQ(adapted->senones, installed_weights->senones);
  EXPECT_EQ(adapted->streams, installed_weights->streams);
  EXPECT_EQ(adapted->densities, installed_weights->densities);
  EXPECT_NE(adapted->weights, installed_weights->weights);

  ASSERT_EQ(Train(dir_ + "/b"), 0);
  EXPECT_EQ(ReadFile(dir_ + "/b/means"), means) << "the same recordings give the same files";
  EXPECT_EQ(ReadFile(dir_ + "/b/sendump"), ReadFile(dir_ + "/a/sendump"));
}

TEST_F(TrainMapTest, RefusesTranscriptsWithWordsTheDictionaryDoesNotHave) {
  std::ofstream(dir_ + "/data/transcripts.tsv", std::ios::app) << "wav/u0001_snr20.wav\tstop qwzxv\n";
  EXPECT_NE(Train(dir_ + "/c"), 0);
  EXPECT_THAT(ReadFile(dir_ + "/stderr.txt"), HasSubstr("words not in"));
  EXPECT_THAT(ReadFile(dir_ + "/stderr.txt"), HasSubstr("qwzxv"));
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/c/means"));
}

}  // namespace
}  // namespace rackscan::speech
