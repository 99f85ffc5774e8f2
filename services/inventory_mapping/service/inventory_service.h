#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_INVENTORY_SERVICE_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_INVENTORY_SERVICE_H_

// The thin gRPC adapter of inventory mapping (rackscan.v1.InventoryMappingService): count sessions and WMS
// queries over the SQLite store, and, for the newest open session, the inventory pipeline (Algorithm 1) fed
// by sensing frames of the session's vehicles. One frame batch is one store transaction. At start-up the
// newest open session is resumed: its map is restored from the store.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "common/sensing_client.h"
#include "rackscan/v1/inventory_mapping.grpc.pb.h"
#include "rackscan/v1/inventory_mapping_options.pb.h"
#include "services/inventory_mapping/map/rack_face_coverage.h"
#include "services/inventory_mapping/pipeline/inventory_pipeline.h"
#include "services/inventory_mapping/service/frame_batch_writer.h"
#include "services/inventory_mapping/store/inventory_store.h"
#include "services/inventory_mapping/store/warehouse_layout.h"

namespace rackscan::inventory {

absl::StatusOr<v1::InventoryMappingOptions> ResolveInventoryMappingOptions(v1::InventoryMappingOptions options);

class InventoryMappingService final : public v1::InventoryMappingService::Service {
 public:
  static absl::StatusOr<std::unique_ptr<InventoryMappingService>> Create(const v1::InventoryMappingOptions& options);
  ~InventoryMappingService() override;

  grpc::Status StartSession(grpc::ServerContext*, const v1::StartSessionRequest*, v1::StartSessionResponse*) override;
  grpc::Status GetSession(grpc::ServerContext*, const v1::GetSessionRequest*, v1::GetSessionResponse*) override;
  grpc::Status ListSessions(grpc::ServerContext*, const v1::ListSessionsRequest*, v1::ListSessionsResponse*) override;
  grpc::Status EndSession(grpc::ServerContext*, const v1::EndSessionRequest*, v1::EndSessionResponse*) override;
  grpc::Status DeleteSession(grpc::ServerContext*, const v1::DeleteSessionRequest*,
                             v1::DeleteSessionResponse*) override;
  grpc::Status CountItems(grpc::ServerContext*, const v1::CountItemsRequest*, v1::CountItemsResponse*) override;
  grpc::Status ListItems(grpc::ServerContext*, const v1::ListItemsRequest*, v1::ListItemsResponse*) override;
  grpc::Status ListUncertainAreas(grpc::ServerContext*, const v1::ListUncertainAreasRequest*,
                                  v1::ListUncertainAreasResponse*) override;
  grpc::Status ImportExpectedCounts(grpc::ServerContext*, const v1::ImportExpectedCountsRequest* request,
                                    v1::ImportExpectedCountsResponse* response) override;
  grpc::Status GetDiscrepancies(grpc::ServerContext*, const v1::GetDiscrepanciesRequest*,
                                v1::GetDiscrepanciesResponse*) override;
  grpc::Status WatchInventory(grpc::ServerContext*, const v1::WatchInventoryRequest*,
                              grpc::ServerWriter<v1::WatchInventoryResponse>*) override;
  grpc::Status ExportSession(grpc::ServerContext*, const v1::ExportSessionRequest*, v1::ExportSessionResponse*) override;
  grpc::Status RenderMap(grpc::ServerContext*, const v1::RenderMapRequest*, v1::RenderMapResponse*) override;
  grpc::Status StreamUncertainAreas(grpc::ServerContext*, const v1::StreamUncertainAreasRequest*,
                                    grpc::ServerWriter<v1::StreamUncertainAreasResponse>*) override;

  // Starts following sensing. Frames of vehicles outside the active session's list (when it has one) are ignored.
  void Start();
  // Stops following sensing and ends every open stream; call before the server's Shutdown.
  void Shutdown();

  // Frames mapped and rejected so far (for status lines and tests).
  uint64_t frames_mapped() const { return frames_mapped_; }

 private:
  struct ActiveSession {
    SessionRecord record;
    std::unique_ptr<InventoryPipeline> pipeline;
    std::optional<mapping::RackFaceCoverage> coverage;  // empty without a layout for the warehouse
    FrameBatchWriter writer;                            // the session's batches, in order
    // The layout's locations as the store assigns them, for the items WatchInventory reports (the store fills
    // its own copy when it writes; a batch it refused for a while is written after it was watched).
    std::optional<LocationIndex> locations;             // empty without a layout for the warehouse
  };
  // What GetSession and ListSessions report of the active session, kept apart from active_ so that they
  // do not wait for a frame being mapped.
  struct Progress {
    std::string session;
    uint64_t frames_mapped = 0;
    double face_coverage = 0.0;
  };
  struct Watcher {
    std::string session;
    std::deque<v1::WatchInventoryResponse> queue;
    uint64_t dropped = 0;
  };

  InventoryMappingService(v1::InventoryMappingOptions options, std::unique_ptr<InventoryStore> store);
  absl::Status Activate(const SessionRecord& record);
  void OnFrame(const v1::Frame& frame);
  void Publish(const std::string& session, std::vector<v1::WatchInventoryResponse> changes);
  absl::StatusOr<std::vector<v1::UncertainArea>> UncertainSnapshot(const std::string& session_name);

  const v1::InventoryMappingOptions options_;
  std::unique_ptr<InventoryStore> store_;
  std::unique_ptr<FrameSubscriber> sensing_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> frames_mapped_{0};

  // Serializes StartSession, EndSession and DeleteSession, so that a session that ended is never activated afterwards (the
  // start activates it after committing it, outside session_mutex_).
  std::mutex lifecycle_mutex_;
  std::mutex session_mutex_;  // guards active_ and serializes the pipeline
  std::unique_ptr<ActiveSession> active_;
  mutable std::mutex progress_mutex_;  // guards progress_
  Progress progress_;
  // Session proto of `record` with the progress fields when it is the active session.
  v1::Session SessionWithProgress(const SessionRecord& record) const;

  std::mutex watch_mutex_;  // guards watchers_ and change_version_
  std::condition_variable changed_;
  std::list<Watcher> watchers_;
  uint64_t change_version_ = 0;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_SERVICE_INVENTORY_SERVICE_H_
