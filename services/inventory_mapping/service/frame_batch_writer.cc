#include "services/inventory_mapping/service/frame_batch_writer.h"

#include <utility>

namespace rackscan::inventory {
namespace {

// Refusals that can pass: the write lock held by another process, a full disk, a failed read or write of the
// file. Anything else (a batch the store finds invalid, a session that ended) would refuse the batch again, so
// it is not kept.
bool MayPass(const absl::Status& status) {
  return absl::IsUnavailable(status) || absl::IsResourceExhausted(status);
}

}  // namespace

FrameBatchWriter::FrameBatchWriter(InventoryStore* store, std::string session, size_t max_pending)
    : store_(store), session_(std::move(session)), max_pending_(max_pending < 1 ? 1 : max_pending) {}

absl::Status FrameBatchWriter::Write(FrameBatch batch) {
  pending_.push_back(std::move(batch));
  return Flush();
}

absl::Status FrameBatchWriter::Flush() {
  while (!pending_.empty()) {
    if (absl::Status status = store_->ApplyFrameBatch(session_, pending_.front()); !status.ok()) {
      if (!MayPass(status)) {
        pending_.pop_front();
        ++dropped_;
        return status;
      }
      while (pending_.size() > max_pending_) {
        pending_.pop_front();
        ++dropped_;
      }
      return status;
    }
    pending_.pop_front();
  }
  return absl::OkStatus();
}

}  // namespace rackscan::inventory
