#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_TRAINER_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_TRAINER_H_

// Training of the builtin detector's BoxNet on simulator renders (rackscan-train-detector).
//
// Data: `frames` labelled frames rendered from simulator seeds [first_seed, last_seed] (all >= 1000, so the
// scoring seeds 1..999 are never seen), an equal share per seed, warehouse preset cycling small / medium /
// large by seed. The last `validation_seeds` seeds are held out for validation (precision / recall at IoU 0.5
// after every epoch); the weights of the best validation F1 are the ones written to `out_path`, rewritten
// whenever the F1 improves (so a usable model exists from the first epoch on).
// Targets (CenterNet): a Gaussian peak of 1 at each positive box centre (visible_fraction >= 0.3) on the
// stride-4 grid, log box size and sub-cell offset at that cell; cells inside boxes of lower visibility are
// left out of the heatmap loss. Loss: penalty-reduced focal loss + L1 on size and offset.
// Augmentation: horizontal flip, brightness / contrast jitter.
// Reproducible for the options (seeded simulator, sampling and initialisation) unless max_train_minutes
// cuts training short.

#include <cstdint>
#include <string>

#include "absl/status/status.h"

namespace rackscan::detection::builtin {

struct TrainOptions {
  uint64_t seed = 1;                // initialisation, batch order, augmentation
  std::string out_path;             // RSBD weights
  std::string log_path;             // CSV, one row per epoch; empty = out_path + ".csv" with the extension replaced
  uint64_t first_seed = 1000;       // simulator seeds, inclusive; first_seed >= 1000
  uint64_t last_seed = 1059;
  int validation_seeds = 4;         // the last seeds of the range, held out
  int frames = 5000;                // rendered frames in total (training + validation)
  int epochs = 20;
  int batch_size = 16;
  double learning_rate = 2e-3;      // Adam, cosine decay to 5 % over the run
  int threads = 2;                  // libtorch and render threads
  double max_train_minutes = 0.0;   // wall-clock cap on the training loop; 0 = none
  std::string init_weights_path;    // RSBD weights to start from (fine-tuning); empty = seeded random init
};

// Renders, trains and writes the weights and the log. INVALID_ARGUMENT for bad options; the status of
// LoadBoxNetWeights when init_weights_path cannot be read.
absl::Status TrainBoxDetector(const TrainOptions& options);

}  // namespace rackscan::detection::builtin

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_TRAINER_H_
