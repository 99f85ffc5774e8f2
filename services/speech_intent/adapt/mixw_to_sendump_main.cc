// rackscan-mixw-to-sendump MIXTURE_WEIGHTS SENDUMP: writes sphinxtrain's s3 mixture_weights (map_adapt's
// adapted weights) as a PocketSphinx sendump, the form the recogniser loads (train_map.sh runs it).

#include <iostream>

#include "services/speech_intent/adapt/sendump_mixture_weights.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: rackscan-mixw-to-sendump MIXTURE_WEIGHTS SENDUMP\n";
    return 2;
  }
  absl::StatusOr<rackscan::speech::MixtureWeights> weights = rackscan::speech::ReadS3MixtureWeights(argv[1]);
  if (!weights.ok()) {
    std::cerr << "rackscan-mixw-to-sendump: " << weights.status().message() << "\n";
    return 1;
  }
  if (absl::Status s = rackscan::speech::WriteSendump(*weights, argv[2]); !s.ok()) {
    std::cerr << "rackscan-mixw-to-sendump: " << s.message() << "\n";
    return 1;
  }
  std::cerr << "rackscan-mixw-to-sendump: " << weights->senones << " senones x " << weights->streams << " streams x "
            << weights->densities << " densities -> " << argv[2] << "\n";
  return 0;
}
