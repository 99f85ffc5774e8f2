#include "services/sensing/frame_log.h"

#include <cstring>

#include "absl/strings/str_cat.h"

namespace rackscan::sensing {
namespace {

constexpr size_t kMagicBytes = sizeof(kFrameLogMagic) - 1;

void PutUint32Le(uint32_t value, char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((value >> (8 * i)) & 0xff);
}

uint32_t GetUint32Le(const unsigned char* in) {
  return uint32_t{in[0]} | (uint32_t{in[1]} << 8) | (uint32_t{in[2]} << 16) | (uint32_t{in[3]} << 24);
}

}  // namespace

absl::StatusOr<FrameLogWriter> FrameLogWriter::Create(const std::string& path) {
  FrameLogWriter writer(path);
  writer.file_.open(path, std::ios::binary | std::ios::trunc);
  if (!writer.file_) return absl::UnavailableError(absl::StrCat("cannot create frame log '", path, "'"));
  writer.file_.write(kFrameLogMagic, kMagicBytes);
  if (!writer.file_) return absl::UnavailableError(absl::StrCat("cannot write frame log '", path, "'"));
  return writer;
}

absl::Status FrameLogWriter::Append(const v1::Frame& frame) {
  const std::string bytes = frame.SerializeAsString();
  if (bytes.size() > kMaxFrameLogRecordBytes) {
    return absl::InvalidArgumentError(absl::StrCat("frame of ", bytes.size(), " bytes is too large for the log"));
  }
  char length[4];
  PutUint32Le(static_cast<uint32_t>(bytes.size()), length);
  file_.write(length, sizeof(length));
  file_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!file_) return absl::UnavailableError(absl::StrCat("cannot append to frame log '", path_, "'"));
  return absl::OkStatus();
}

absl::Status FrameLogWriter::Flush() {
  file_.flush();
  if (!file_) return absl::UnavailableError(absl::StrCat("cannot flush frame log '", path_, "'"));
  return absl::OkStatus();
}

absl::StatusOr<FrameLogReader> FrameLogReader::Open(const std::string& path) {
  FrameLogReader reader(path);
  reader.file_.open(path, std::ios::binary);
  if (!reader.file_) return absl::NotFoundError(absl::StrCat("cannot open frame log '", path, "'"));
  char magic[kMagicBytes];
  reader.file_.read(magic, kMagicBytes);
  if (reader.file_.gcount() != static_cast<std::streamsize>(kMagicBytes) ||
      std::memcmp(magic, kFrameLogMagic, kMagicBytes) != 0) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' is not a rackscan frame log (no RSCNLOG1 magic)"));
  }
  return reader;
}

absl::StatusOr<std::optional<v1::Frame>> FrameLogReader::Next() {
  unsigned char length_bytes[4];
  file_.read(reinterpret_cast<char*>(length_bytes), sizeof(length_bytes));
  if (file_.gcount() == 0) return std::optional<v1::Frame>();
  if (file_.gcount() != 4) {
    return absl::DataLossError(absl::StrCat(path_, ": torn record header after ", records_read_, " frames"));
  }
  const uint32_t length = GetUint32Le(length_bytes);
  if (length > kMaxFrameLogRecordBytes) {
    return absl::DataLossError(absl::StrCat(path_, ": record ", records_read_, " claims ", length, " bytes"));
  }
  std::string bytes(length, '\0');
  file_.read(bytes.data(), length);
  if (file_.gcount() != static_cast<std::streamsize>(length)) {
    return absl::DataLossError(absl::StrCat(path_, ": torn record after ", records_read_, " frames"));
  }
  v1::Frame frame;
  if (!frame.ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat(path_, ": record ", records_read_, " is not a Frame"));
  }
  ++records_read_;
  return std::optional<v1::Frame>(std::move(frame));
}

}  // namespace rackscan::sensing
