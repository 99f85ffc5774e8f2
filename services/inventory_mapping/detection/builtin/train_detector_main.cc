// rackscan-train-detector: trains the builtin box detector on simulator renders (see trainer.h).
//
//   rackscan-train-detector --seed S --out FILE [--train-seeds A-B] [--frames N] [--epochs E]
//       [--batch B] [--lr 0.002] [--threads T] [--validation-seeds K] [--max-train-minutes M] [--log CSV]
//       [--init WEIGHTS]   (start from these weights instead of a seeded random initialisation)

#include <cstdint>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "services/inventory_mapping/detection/builtin/trainer.h"

namespace {

constexpr char kUsage[] =
    "usage: rackscan-train-detector --seed S --out FILE [--train-seeds A-B] [--frames N] [--epochs E] [--batch B]\n"
    "       [--lr LR] [--threads T] [--validation-seeds K] [--max-train-minutes M] [--log CSV] [--init WEIGHTS]\n";

int Fail(const std::string& message) {
  std::cerr << "rackscan-train-detector: " << message << "\n" << kUsage;
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> flags;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || i + 1 >= argc) return Fail("bad argument '" + arg + "'");
    flags[arg.substr(2)] = argv[++i];
  }
  rackscan::detection::builtin::TrainOptions options;
  bool have_seed = false;
  for (const auto& [name, value] : flags) {
    bool ok = true;
    if (name == "seed") {
      ok = absl::SimpleAtoi(value, &options.seed);
      have_seed = ok;
    } else if (name == "out") {
      options.out_path = value;
    } else if (name == "init") {
      options.init_weights_path = value;
    } else if (name == "log") {
      options.log_path = value;
    } else if (name == "train-seeds") {
      const std::vector<std::string> parts = absl::StrSplit(value, '-');
      ok = parts.size() == 2 && absl::SimpleAtoi(parts[0], &options.first_seed) &&
           absl::SimpleAtoi(parts[1], &options.last_seed);
    } else if (name == "frames") {
      ok = absl::SimpleAtoi(value, &options.frames);
    } else if (name == "epochs") {
      ok = absl::SimpleAtoi(value, &options.epochs);
    } else if (name == "batch") {
      ok = absl::SimpleAtoi(value, &options.batch_size);
    } else if (name == "lr") {
      ok = absl::SimpleAtod(value, &options.learning_rate);
    } else if (name == "threads") {
      ok = absl::SimpleAtoi(value, &options.threads);
    } else if (name == "validation-seeds") {
      ok = absl::SimpleAtoi(value, &options.validation_seeds);
    } else if (name == "max-train-minutes") {
      ok = absl::SimpleAtod(value, &options.max_train_minutes);
    } else {
      return Fail("unknown flag --" + name);
    }
    if (!ok) return Fail("bad value '" + value + "' for --" + name);
  }
  if (!have_seed) return Fail("--seed is required");
  if (options.out_path.empty()) return Fail("--out is required");
  if (absl::Status status = rackscan::detection::builtin::TrainBoxDetector(options); !status.ok()) {
    return Fail(std::string(status.message()));
  }
  return 0;
}
