#include "services/sensing/frame_log.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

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

namespace {

// The byte length of the whole records at the start of the log open on `fd`, `size` bytes long (magic
// included): where a torn tail begins, or `size`. -1 when the file does not start with the magic.
int64_t ReadableLength(int fd, int64_t size) {
  char magic[kMagicBytes];
  if (size < static_cast<int64_t>(kMagicBytes) ||
      ::pread(fd, magic, kMagicBytes, 0) != static_cast<ssize_t>(kMagicBytes) ||
      std::memcmp(magic, kFrameLogMagic, kMagicBytes) != 0) {
    return -1;
  }
  int64_t good = static_cast<int64_t>(kMagicBytes);
  while (good + 4 <= size) {
    unsigned char length_bytes[4];
    if (::pread(fd, length_bytes, sizeof(length_bytes), good) != 4) break;
    const uint32_t length = GetUint32Le(length_bytes);
    if (length > kMaxFrameLogRecordBytes || good + 4 + static_cast<int64_t>(length) > size) break;
    good += 4 + static_cast<int64_t>(length);
  }
  return good;
}

}  // namespace

absl::StatusOr<FrameLogWriter> FrameLogWriter::Create(const std::string& path) { return Open(path, false, 0); }

absl::StatusOr<FrameLogWriter> FrameLogWriter::OpenForAppend(const std::string& path, uint64_t max_bytes) {
  return Open(path, true, max_bytes);
}

absl::StatusOr<FrameLogWriter> FrameLogWriter::Open(const std::string& path, bool append, uint64_t max_bytes) {
  FrameLogWriter writer(path);
  writer.max_bytes_ = max_bytes;
  writer.lock_fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (writer.lock_fd_ < 0) {
    return absl::UnavailableError(absl::StrCat("cannot create frame log '", path, "': ", std::strerror(errno)));
  }
  if (::flock(writer.lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("frame log '", path, "' is being written by another process; give each its own file"));
  }
  const off_t size = ::lseek(writer.lock_fd_, 0, SEEK_END);
  int64_t keep = 0;
  if (append && size > 0) {
    keep = ReadableLength(writer.lock_fd_, size);
    if (keep < 0) {
      return absl::FailedPreconditionError(
          absl::StrCat("'", path, "' is not a rackscan frame log (no RSCNLOG1 magic); it was left as it is"));
    }
  }
  if (::ftruncate(writer.lock_fd_, keep) != 0) {
    return absl::UnavailableError(absl::StrCat("cannot truncate frame log '", path, "': ", std::strerror(errno)));
  }
  writer.file_.open(path, std::ios::binary | std::ios::app);
  if (!writer.file_) return absl::UnavailableError(absl::StrCat("cannot open frame log '", path, "'"));
  if (keep == 0) writer.file_.write(kFrameLogMagic, kMagicBytes);
  writer.file_.flush();
  if (!writer.file_) return absl::UnavailableError(absl::StrCat("cannot write frame log '", path, "'"));
  writer.size_bytes_ = keep == 0 ? kMagicBytes : static_cast<uint64_t>(keep);
  return writer;
}

FrameLogWriter::FrameLogWriter(FrameLogWriter&& other) noexcept
    : path_(std::move(other.path_)),
      lock_fd_(std::exchange(other.lock_fd_, -1)),
      file_(std::move(other.file_)),
      max_bytes_(other.max_bytes_),
      size_bytes_(other.size_bytes_) {}

FrameLogWriter& FrameLogWriter::operator=(FrameLogWriter&& other) noexcept {
  if (this != &other) {
    if (lock_fd_ >= 0) ::close(lock_fd_);
    path_ = std::move(other.path_);
    lock_fd_ = std::exchange(other.lock_fd_, -1);
    file_ = std::move(other.file_);
    max_bytes_ = other.max_bytes_;
    size_bytes_ = other.size_bytes_;
  }
  return *this;
}

FrameLogWriter::~FrameLogWriter() {
  if (file_.is_open()) file_.flush();
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

absl::Status FrameLogWriter::Append(const v1::Frame& frame) {
  const std::string bytes = frame.SerializeAsString();
  if (bytes.size() > kMaxFrameLogRecordBytes) {
    return absl::InvalidArgumentError(absl::StrCat("frame of ", bytes.size(), " bytes is too large for the log"));
  }
  char length[4];
  const uint64_t record_bytes = sizeof(length) + bytes.size();
  if (max_bytes_ > 0 && size_bytes_ + record_bytes > max_bytes_) {
    return absl::ResourceExhaustedError(absl::StrCat("frame log '", path_, "' has reached its limit of ", max_bytes_,
                                                     " bytes (record_max_bytes); later frames are not recorded"));
  }
  PutUint32Le(static_cast<uint32_t>(bytes.size()), length);
  file_.write(length, sizeof(length));
  file_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file_.flush();
  if (!file_) {
    // Whatever part of the record reached the file is cut off, and the stream reopened, so that the log stays
    // readable and the next frame is tried afresh (until 2026-12-25 one failed write ended the recording until
    // a restart; found in review).
    const int error = errno;
    file_.clear();
    file_.close();
    const bool cut = ::ftruncate(lock_fd_, static_cast<off_t>(size_bytes_)) == 0;
    file_.open(path_, std::ios::binary | std::ios::app);
    return absl::UnavailableError(absl::StrCat("cannot append to frame log '", path_, "' (", std::strerror(error), ")",
                                               cut ? "" : "; its torn last record could not be cut off"));
  }
  size_bytes_ += record_bytes;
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
