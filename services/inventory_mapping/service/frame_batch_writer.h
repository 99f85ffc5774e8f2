#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_FRAME_BATCH_WRITER_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_FRAME_BATCH_WRITER_H_

// Writes one session's frame batches to the store in the order the map made them. A batch carries only the
// changes of its frame, so one the store refuses for a while (UNAVAILABLE: a lock held past the busy timeout;
// RESOURCE_EXHAUSTED: a full disk) must not be dropped: it is kept and written before the next, and the store
// catches up with the map once it accepts writes again. At most `max_pending` batches are kept; beyond that
// the oldest is dropped and counted, and the stored session may then lack changes until it is resumed from the
// store. A batch refused for any other reason would be refused again: it is dropped and counted at once.
//
// Threading: not thread-safe; the service calls it under its session lock.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>

#include "absl/status/status.h"
#include "services/inventory_mapping/store/inventory_store.h"

namespace rackscan::inventory {

class FrameBatchWriter {
 public:
  FrameBatchWriter(InventoryStore* store, std::string session, size_t max_pending);

  // Writes the kept batches and then `batch`, each in its own transaction, oldest first. At the first refusal
  // it keeps that batch and the ones after it (or drops the refused one, as above), and returns the error.
  absl::Status Write(FrameBatch batch);

  // Writes the kept batches, oldest first, as Write does without a new one (before a session ends, say).
  absl::Status Flush();

  size_t pending() const { return pending_.size(); }
  uint64_t dropped() const { return dropped_; }

 private:
  InventoryStore* store_;
  std::string session_;
  size_t max_pending_;
  std::deque<FrameBatch> pending_;
  uint64_t dropped_ = 0;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_FRAME_BATCH_WRITER_H_
