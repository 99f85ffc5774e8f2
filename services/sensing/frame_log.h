#ifndef RACKSCAN_SERVICES_SENSING_FRAME_LOG_H_
#define RACKSCAN_SERVICES_SENSING_FRAME_LOG_H_

// The frame log file: the 8-byte magic "RSCNLOG1", then records, each a little-endian uint32 byte length
// followed by one serialized rackscan.v1.Frame. Appending is crash-safe in the sense that a torn last record
// is detected and reported by the reader (DATA_LOSS) while every record before it stays readable.

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "rackscan/v1/sensor.pb.h"

namespace rackscan::sensing {

inline constexpr char kFrameLogMagic[] = "RSCNLOG1";
inline constexpr uint32_t kMaxFrameLogRecordBytes = 256u * 1024u * 1024u;

// One writer per file: the file is locked (flock) for as long as the writer lives, and a second writer of it,
// in this process or another, is refused with FAILED_PRECONDITION.
class FrameLogWriter {
 public:
  // Creates or truncates `path` and writes the magic (a new log, as rackscan-import writes).
  static absl::StatusOr<FrameLogWriter> Create(const std::string& path);
  // Opens `path` to append to it (a recording that goes on across restarts): a missing or empty file gets the
  // magic; a torn last record, left by a crash, is cut off so that what is appended stays readable; a file
  // that is not a frame log is refused with FAILED_PRECONDITION and left as it is.
  // With `max_bytes` > 0 the file grows to at most that many bytes: Append then refuses the frame with
  // RESOURCE_EXHAUSTED (a recording at 10 Hz per vehicle writes about 22 MB/s per vehicle).
  static absl::StatusOr<FrameLogWriter> OpenForAppend(const std::string& path, uint64_t max_bytes = 0);
  FrameLogWriter(FrameLogWriter&& other) noexcept;
  FrameLogWriter& operator=(FrameLogWriter&& other) noexcept;
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;
  ~FrameLogWriter();
  // A failed write (disk full, an I/O error) is cut off the file, so the log stays readable and a later
  // Append may succeed: UNAVAILABLE, and the next frame is tried again.
  absl::Status Append(const v1::Frame& frame);
  absl::Status Flush();

 private:
  explicit FrameLogWriter(std::string path) : path_(std::move(path)) {}
  static absl::StatusOr<FrameLogWriter> Open(const std::string& path, bool append, uint64_t max_bytes);
  std::string path_;
  int lock_fd_ = -1;  // holds the flock
  std::ofstream file_;
  uint64_t max_bytes_ = 0;   // 0: no limit
  uint64_t size_bytes_ = 0;  // the file's length after the last whole record
};

class FrameLogReader {
 public:
  // INVALID_ARGUMENT when the file does not start with the magic; NOT_FOUND when it cannot be opened.
  static absl::StatusOr<FrameLogReader> Open(const std::string& path);
  // The next frame, nullopt at a clean end of file, DATA_LOSS for a torn or corrupt record.
  absl::StatusOr<std::optional<v1::Frame>> Next();

 private:
  explicit FrameLogReader(std::string path) : path_(std::move(path)) {}
  std::string path_;
  std::ifstream file_;
  uint64_t records_read_ = 0;
};

}  // namespace rackscan::sensing

#endif  // RACKSCAN_SERVICES_SENSING_FRAME_LOG_H_
