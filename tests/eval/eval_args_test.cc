#include "tests/eval/eval_args.h"

#include <gtest/gtest.h>

#include <vector>

namespace rackscan::eval {
namespace {

absl::StatusOr<EvalArgs> ParseAll(std::vector<const char*> argv) {
  argv.insert(argv.begin(), "rackscan-eval");
  return EvalArgs::Parse(static_cast<int>(argv.size()), argv.data(), 1);
}

TEST(EvalArgsTest, ReadsValuesInBothSpellingsAndBareSwitches) {
  const absl::StatusOr<EvalArgs> args = ParseAll({"--seed", "7", "--scale=0.5", "--json", "--details", "false"});
  ASSERT_TRUE(args.ok()) << args.status();
  EXPECT_EQ(*args->GetInt("seed", 0), 7);
  EXPECT_DOUBLE_EQ(*args->GetDouble("scale", 1.0), 0.5);
  EXPECT_TRUE(args->GetBool("json"));
  EXPECT_FALSE(args->GetBool("details"));
  EXPECT_FALSE(args->GetBool("absent"));
  EXPECT_EQ(args->GetString("name", "fallback"), "fallback");
  EXPECT_TRUE(args->Finish().ok()) << args->Finish();
}

TEST(EvalArgsTest, APositionalArgumentIsRefused) {
  const absl::StatusOr<EvalArgs> args = ParseAll({"--seed", "7", "8"});
  ASSERT_FALSE(args.ok());
  EXPECT_EQ(args.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(args.status().message().find("'8'"), std::string::npos) << args.status();
}

TEST(EvalArgsTest, AFlagNobodyAskedForIsNamed) {
  const absl::StatusOr<EvalArgs> args = ParseAll({"--sead", "3"});
  ASSERT_TRUE(args.ok());
  EXPECT_EQ(*args->GetInt("seed", 1), 1);
  const absl::Status finished = args->Finish();
  EXPECT_EQ(finished.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(finished.message().find("--sead"), std::string::npos) << finished;
}

TEST(EvalArgsTest, ASeedMustBeAWholeNumberNotBelowZero) {
  const absl::StatusOr<EvalArgs> args = ParseAll({"--seed", "-3", "--other-seed", "x"});
  ASSERT_TRUE(args.ok());
  const absl::StatusOr<int64_t> negative = args->GetSeed("seed", 1);
  EXPECT_EQ(negative.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(negative.status().message().find("--seed"), std::string::npos) << negative.status();
  EXPECT_EQ(args->GetSeed("other-seed", 1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(*args->GetSeed("absent-seed", 7), 7);
}

// A value after a switch was meant for something else; taking it as "true" would hide the mistake.
TEST(EvalArgsTest, ASwitchGivenAValueThatIsNoBooleanIsRefused) {
  const absl::StatusOr<EvalArgs> args = ParseAll({"--json", "--details", "41"});
  ASSERT_TRUE(args.ok());
  EXPECT_TRUE(args->GetBool("json"));
  EXPECT_FALSE(args->GetBool("details"));
  const absl::Status finished = args->Finish();
  EXPECT_EQ(finished.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(finished.message().find("--details"), std::string::npos) << finished;
  EXPECT_NE(finished.message().find("'41'"), std::string::npos) << finished;
}

}  // namespace
}  // namespace rackscan::eval
