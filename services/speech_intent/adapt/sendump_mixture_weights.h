#ifndef RACKSCAN_SERVICES_SPEECH_INTENT_ADAPT_SENDUMP_MIXTURE_WEIGHTS_H_
#define RACKSCAN_SERVICES_SPEECH_INTENT_ADAPT_SENDUMP_MIXTURE_WEIGHTS_H_

// The mixture weights of a PocketSphinx acoustic model, between the two files that hold them (both ways):
// - `sendump`, PocketSphinx's 8-bit quantised form (the only one Debian's pocketsphinx-en-us ships), and
// - `mixture_weights`, sphinxtrain's float32 "s3" form, which its `bw` and `map_adapt` need to adapt a model.
// sphinxtrain's own converter (python/cmusphinx/sendump.py) is Python 2 and does not run on Debian 12.

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace rackscan::speech {

// Mixture weights, weight(senone, feature stream, density); each (senone, stream) row sums to 1.
struct MixtureWeights {
  int senones = 0;
  int streams = 0;
  int densities = 0;
  // Row-major [senone][stream][density].
  std::vector<float> weights;

  float At(int senone, int stream, int density) const {
    return weights[(static_cast<size_t>(senone) * streams + stream) * densities + density];
  }
};

// The dimensions of a sendump's weights.
struct SendumpShape {
  int senones = 0;
  int streams = 0;
  int densities = 0;
  bool operator==(const SendumpShape& other) const {
    return senones == other.senones && streams == other.streams && densities == other.densities;
  }
};

// Checks that a file is a well-formed sendump (the header and a size that matches its dimensions) without
// decoding the weights; the errors are ReadSendump's. PocketSphinx itself does not check the size, and crashes
// on a truncated sendump, so a recogniser checks an adapted one with this first.
absl::StatusOr<SendumpShape> ReadSendumpShape(const std::string& path);

// Reads a PocketSphinx sendump file (the header-described form with `feature_count`, `mixw_shift` and
// `cluster_count 0`). A stored byte q means weight 1.0001^-(q << mixw_shift), PocketSphinx's log base and
// shift. Rows are renormalised to sum to 1 (quantisation leaves them a little off). INVALID_ARGUMENT naming
// the file for anything that is not such a file (clustered sendumps are refused: PocketSphinx's en-us has none).
absl::StatusOr<MixtureWeights> ReadSendump(const std::string& path);

// Writes the weights as a PocketSphinx sendump (`-sendump`), the form ReadSendump reads: the weight w becomes
// the byte ceil(-log_1.0001(w) / 2^10), clamped to 0..255 (so weights below about 1e-11 are 1e-11), stored
// [stream][density][senone] after a header (`cluster_count 0`, `codebook_count 1`, `feature_count`) padded so
// that the bytes start 4-byte aligned, as PocketSphinx memory-maps them. This is how an adapted model's
// mixture weights (map_adapt's float output) go back to PocketSphinx.
absl::Status WriteSendump(const MixtureWeights& mixture_weights, const std::string& path);

// Writes sphinxtrain's s3 `mixture_weights` file (header, byte-order magic, dimensions, float32 data,
// checksum), the form `bw -hmmdir` and `map_adapt -mixwfn` read.
absl::Status WriteS3MixtureWeights(const MixtureWeights& mixture_weights, const std::string& path);

// Reads that s3 form back (for tests and checks); verifies the checksum when the header announces one.
absl::StatusOr<MixtureWeights> ReadS3MixtureWeights(const std::string& path);

}  // namespace rackscan::speech

#endif  // RACKSCAN_SERVICES_SPEECH_INTENT_ADAPT_SENDUMP_MIXTURE_WEIGHTS_H_
