// rackscan-sendump-to-mixw SENDUMP MIXTURE_WEIGHTS: writes the mixture weights of a PocketSphinx model's
// sendump as sphinxtrain's s3 mixture_weights file, which bw and map_adapt need (train_map.sh runs it).

#include <iostream>

#include "services/speech_intent/adapt/sendump_mixture_weights.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: rackscan-sendump-to-mixw SENDUMP MIXTURE_WEIGHTS\n";
    return 2;
  }
  absl::StatusOr<rackscan::speech::MixtureWeights> weights = rackscan::speech::ReadSendump(argv[1]);
  if (!weights.ok()) {
    std::cerr << "rackscan-sendump-to-mixw: " << weights.status().message() << "\n";
    return 1;
  }
  if (absl::Status s = rackscan::speech::WriteS3MixtureWeights(*weights, argv[2]); !s.ok()) {
    std::cerr << "rackscan-sendump-to-mixw: " << s.message() << "\n";
    return 1;
  }
  std::cerr << "rackscan-sendump-to-mixw: " << weights->senones << " senones x " << weights->streams << " streams x "
            << weights->densities << " densities -> " << argv[2] << "\n";
  return 0;
}
