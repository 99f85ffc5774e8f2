#include "services/speech_intent/adapt/sendump_mixture_weights.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include "absl/strings/string_view.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace rackscan::speech {
namespace {

// PocketSphinx's log base and the shift of its 8-bit senone scores (SENSCR_SHIFT).
constexpr double kLogBase = 1.0001;
constexpr int kDefaultMixwShift = 10;
// The s3 files' byte-order magic, written and read little-endian.
constexpr uint32_t kByteOrderMagic = 0x11223344;
// Header strings of a sendump are length-prefixed; anything longer is not a sendump.
constexpr int32_t kMaxHeaderStringBytes = 4096;

absl::Status Bad(const std::string& path, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", why));
}

// A little-endian reader over the whole file, failing rather than reading past the end.
class ByteReader {
 public:
  explicit ByteReader(std::string bytes) : bytes_(std::move(bytes)) {}
  bool Int32(int32_t* out) { return Copy(out, 4); }
  bool Uint32(uint32_t* out) { return Copy(out, 4); }
  bool Bytes(size_t n, std::string* out) {
    if (bytes_.size() - pos_ < n) return false;
    out->assign(bytes_, pos_, n);
    pos_ += n;
    return true;
  }
  const unsigned char* Here() const { return reinterpret_cast<const unsigned char*>(bytes_.data()) + pos_; }
  size_t Left() const { return bytes_.size() - pos_; }
  void Skip(size_t n) { pos_ += n; }

 private:
  bool Copy(void* out, size_t n) {
    if (bytes_.size() - pos_ < n) return false;
    std::memcpy(out, bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  std::string bytes_;
  size_t pos_ = 0;
};

absl::StatusOr<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// sphinxbase's running checksum over 32-bit words (bio.c).
uint32_t AccumulateChecksum(uint32_t sum, uint32_t word) { return ((sum << 20) | (sum >> 12)) + word; }

// A sendump's header and dimensions, validated against the file's size; `in` is left at the weight bytes.
struct SendumpHeader {
  SendumpShape shape;
  int mixw_shift = kDefaultMixwShift;
};

absl::StatusOr<SendumpHeader> ParseSendumpHeader(const std::string& path, ByteReader* in) {
  SendumpHeader header;
  int feature_count = -1;
  int cluster_count = 0;
  for (bool first = true;; first = false) {
    int32_t length = 0;
    if (!in->Int32(&length)) return Bad(path, "ends inside its header");
    if (length == 0) break;
    std::string text;
    if (length < 0 || length > kMaxHeaderStringBytes || !in->Bytes(length, &text)) {
      return Bad(path, first ? "is not a PocketSphinx sendump (no length-prefixed header; big-endian files are not read)"
                             : "has a corrupt header string");
    }
    if (!text.empty() && text.back() == '\0') text.pop_back();
    const std::vector<absl::string_view> parts = absl::StrSplit(text, ' ');
    int value = 0;
    if (parts.size() != 2 || !absl::SimpleAtoi(parts[1], &value)) continue;
    if (parts[0] == "feature_count") feature_count = value;
    if (parts[0] == "mixw_shift") header.mixw_shift = value;
    if (parts[0] == "cluster_count") cluster_count = value;
  }
  if (feature_count < 1) return Bad(path, "has no feature_count in its header");
  if (cluster_count != 0) return Bad(path, "is a clustered sendump, which this reader does not expand");
  if (header.mixw_shift < 0 || header.mixw_shift > 16) return Bad(path, "has a mixw_shift outside 0..16");
  int32_t densities = 0;
  int32_t senones = 0;
  if (!in->Int32(&densities) || !in->Int32(&senones) || densities < 1 || senones < 1) {
    return Bad(path, "has no valid density and senone counts after its header");
  }
  const size_t count = static_cast<size_t>(feature_count) * densities * senones;
  if (in->Left() != count) {
    return Bad(path, absl::StrCat("holds ", in->Left(), " weight bytes, expected ", feature_count, " streams x ",
                                  densities, " densities x ", senones, " senones = ", count));
  }
  header.shape = SendumpShape{senones, feature_count, densities};
  return header;
}

}  // namespace

absl::StatusOr<SendumpShape> ReadSendumpShape(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  ByteReader in(*std::move(bytes));
  absl::StatusOr<SendumpHeader> header = ParseSendumpHeader(path, &in);
  if (!header.ok()) return header.status();
  return header->shape;
}

absl::StatusOr<MixtureWeights> ReadSendump(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  ByteReader in(*std::move(bytes));
  absl::StatusOr<SendumpHeader> header = ParseSendumpHeader(path, &in);
  if (!header.ok()) return header.status();
  const int feature_count = header->shape.streams;
  const int densities = header->shape.densities;
  const int senones = header->shape.senones;
  const int mixw_shift = header->mixw_shift;
  const size_t count = static_cast<size_t>(feature_count) * densities * senones;
  MixtureWeights out;
  out.senones = senones;
  out.streams = feature_count;
  out.densities = densities;
  out.weights.assign(count, 0.0F);
  // Stored [stream][density][senone]; kept [senone][stream][density].
  const unsigned char* q = in.Here();
  const double log_base = std::log(kLogBase);
  for (int f = 0; f < feature_count; ++f) {
    for (int d = 0; d < densities; ++d) {
      for (int s = 0; s < senones; ++s, ++q) {
        const double log_weight = -static_cast<double>(static_cast<uint32_t>(*q) << mixw_shift) * log_base;
        out.weights[(static_cast<size_t>(s) * feature_count + f) * densities + d] = static_cast<float>(std::exp(log_weight));
      }
    }
  }
  for (size_t row = 0; row < static_cast<size_t>(senones) * feature_count; ++row) {
    float* w = out.weights.data() + row * densities;
    double sum = 0.0;
    for (int d = 0; d < densities; ++d) sum += w[d];
    if (sum <= 0.0) return Bad(path, absl::StrCat("has an all-zero weight row (senone ", row / feature_count, ")"));
    for (int d = 0; d < densities; ++d) w[d] = static_cast<float>(w[d] / sum);
  }
  return out;
}

absl::Status WriteSendump(const MixtureWeights& m, const std::string& path) {
  const size_t count = static_cast<size_t>(m.senones) * m.streams * m.densities;
  if (m.senones < 1 || m.streams < 1 || m.densities < 1 || m.weights.size() != count) {
    return absl::InvalidArgumentError("mixture weights: dimensions do not match the number of weights");
  }
  std::string bytes;
  auto int32 = [&bytes](int32_t value) { bytes.append(reinterpret_cast<const char*>(&value), sizeof value); };
  auto header_string = [&](const std::string& text) {
    int32(static_cast<int32_t>(text.size() + 1));
    bytes.append(text);
    bytes.push_back('\0');
  };
  header_string("cluster_count 0");
  header_string("codebook_count 1");
  header_string(absl::StrCat("feature_count ", m.streams));
  // Pad with a string of '!' so that the terminator and the two counts end on a 4-byte boundary.
  const size_t after_padding_record = bytes.size() + 4 + 4 + 8;  // padding length, terminator, two counts
  const size_t padding_bytes = (4 - after_padding_record % 4) % 4;
  header_string(std::string(padding_bytes == 0 ? 3 : padding_bytes - 1, '!'));
  int32(0);
  int32(m.densities);
  int32(m.senones);
  const double log_base = std::log(kLogBase);
  const double step = static_cast<double>(1 << kDefaultMixwShift);
  for (int f = 0; f < m.streams; ++f) {
    for (int d = 0; d < m.densities; ++d) {
      for (int s = 0; s < m.senones; ++s) {
        const double w = m.At(s, f, d);
        if (!(w >= 0.0 && w <= 1.0)) {
          return absl::InvalidArgumentError(
              absl::StrCat("mixture weights: weight ", w, " of senone ", s, " is not in [0, 1]"));
        }
        const double level = w > 0.0 ? std::ceil(-std::log(w) / log_base / step) : 255.0;
        bytes.push_back(static_cast<char>(static_cast<unsigned char>(std::clamp(level, 0.0, 255.0))));
      }
    }
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return absl::DataLossError(absl::StrCat("writing ", path, " failed"));
  return absl::OkStatus();
}

absl::Status WriteS3MixtureWeights(const MixtureWeights& m, const std::string& path) {
  const size_t count = static_cast<size_t>(m.senones) * m.streams * m.densities;
  if (m.senones < 1 || m.streams < 1 || m.densities < 1 || m.weights.size() != count) {
    return absl::InvalidArgumentError("mixture weights: dimensions do not match the number of weights");
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
  out << "s3\nversion 1.0\nchksum0 yes\nendhdr\n";
  uint32_t checksum = 0;
  auto word = [&](uint32_t w, bool summed) {
    out.write(reinterpret_cast<const char*>(&w), sizeof w);
    if (summed) checksum = AccumulateChecksum(checksum, w);
  };
  word(kByteOrderMagic, false);
  for (uint32_t dim : {static_cast<uint32_t>(m.senones), static_cast<uint32_t>(m.streams),
                       static_cast<uint32_t>(m.densities), static_cast<uint32_t>(count)}) {
    word(dim, true);
  }
  for (float w : m.weights) {
    uint32_t bits = 0;
    std::memcpy(&bits, &w, sizeof bits);
    word(bits, true);
  }
  word(checksum, false);
  out.close();
  if (!out) return absl::DataLossError(absl::StrCat("writing ", path, " failed"));
  return absl::OkStatus();
}

absl::StatusOr<MixtureWeights> ReadS3MixtureWeights(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  const std::string end_marker = "endhdr\n";
  const size_t end = bytes->find(end_marker);
  if (bytes->rfind("s3\n", 0) != 0 || end == std::string::npos) return Bad(path, "is not an s3 file (no s3 header)");
  const bool has_checksum = bytes->substr(0, end).find("chksum0") != std::string::npos;
  ByteReader in(*std::move(bytes));
  in.Skip(end + end_marker.size());
  uint32_t magic = 0;
  if (!in.Uint32(&magic) || magic != kByteOrderMagic) return Bad(path, "has no little-endian byte-order magic");
  uint32_t dims[4] = {0, 0, 0, 0};
  uint32_t checksum = 0;
  for (uint32_t& d : dims) {
    if (!in.Uint32(&d)) return Bad(path, "ends inside its dimensions");
    checksum = AccumulateChecksum(checksum, d);
  }
  const size_t count = static_cast<size_t>(dims[0]) * dims[1] * dims[2];
  if (count == 0 || count != dims[3] || in.Left() != count * 4 + (has_checksum ? 4 : 0)) {
    return Bad(path, "has dimensions that do not match its size");
  }
  MixtureWeights out;
  out.senones = static_cast<int>(dims[0]);
  out.streams = static_cast<int>(dims[1]);
  out.densities = static_cast<int>(dims[2]);
  out.weights.resize(count);
  for (float& w : out.weights) {
    uint32_t bits = 0;
    in.Uint32(&bits);
    checksum = AccumulateChecksum(checksum, bits);
    std::memcpy(&w, &bits, sizeof bits);
  }
  if (has_checksum) {
    uint32_t stored = 0;
    in.Uint32(&stored);
    if (stored != checksum) return Bad(path, "fails its checksum (the file is damaged)");
  }
  return out;
}

}  // namespace rackscan::speech
