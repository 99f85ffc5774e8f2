#include "services/inventory_mapping/service/inventory_service.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <sstream>

#include <google/protobuf/util/time_util.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "common/cloud_codec.h"
#include "common/image_codec.h"
#include "common/logging.h"
#include "common/proto_geometry.h"
#include "common/server_bootstrap.h"
#include "common/status_conversion.h"
#include "services/inventory_mapping/service/map_renderer.h"
#include "services/inventory_mapping/service/session_map.h"

namespace rackscan::inventory {
namespace {

// Frame batches kept while the store refuses writes: 5 minutes of one vehicle's frames at 10 Hz.
constexpr size_t kMaxPendingFrameBatches = 3000;
// A line that could come once per frame goes out for the first event and then every this many.
constexpr uint64_t kPerFrameLinesEvery = 100;

constexpr char kDefaultDatabase[] = "inventory.db";
constexpr char kDefaultDetector[] = "builtin";
constexpr double kDefaultTrackingThreshold = 0.3;
constexpr double kDefaultDetectionThreshold = 0.5;
constexpr double kDefaultPixelsPerMetre = 20.0;
constexpr size_t kWatcherQueueLimit = 1024;
// What a stream that the service's shutdown ends says (UNAVAILABLE: the client may retry after the restart).
// StreamUncertainAreas' retries of a failed read of the areas, and how often it logs one.
constexpr std::chrono::milliseconds kFirstReadRetryDelay{500};
constexpr std::chrono::milliseconds kMaxReadRetryDelay{5000};
constexpr uint64_t kReadFailureLogEvery = 20;
constexpr char kShuttingDownMessage[] = "inventory mapping is shutting down; reconnect when it is back";

google::protobuf::Timestamp ToTimestamp(absl::Time time) {
  return google::protobuf::util::TimeUtil::NanosecondsToTimestamp(absl::ToUnixNanos(time));
}

v1::Session ToProto(const SessionRecord& record) {
  v1::Session session;
  session.set_name(record.name);
  session.set_zone(record.zone);
  session.set_state(record.state == SessionState::kOpen ? v1::SESSION_STATE_OPEN : v1::SESSION_STATE_ENDED);
  *session.mutable_start_time() = ToTimestamp(record.start_time);
  if (record.end_time.has_value()) *session.mutable_end_time() = ToTimestamp(*record.end_time);
  session.set_counted_items(record.counted_items);
  session.set_uncertain_areas(record.uncertain_areas);
  for (const std::string& id : record.vehicle_ids) session.add_vehicle_ids(id);
  return session;
}

v1::Item ToProto(const ItemRecord& record) {
  v1::Item item;
  item.set_name(record.name);
  *item.mutable_cuboid() = rackscan::ToProto(record.cuboid, "map");
  item.set_confidence(record.confidence);
  item.set_observations(record.observations);
  *item.mutable_first_seen() = ToTimestamp(record.first_seen);
  *item.mutable_last_seen() = ToTimestamp(record.last_seen);
  item.set_vehicle_id(record.vehicle_id);
  item.set_location_code(record.location_code);
  return item;
}

v1::UncertainArea ToProto(const UncertainAreaRecord& record) {
  v1::UncertainArea area;
  area.set_name(record.name);
  *area.mutable_cuboid() = rackscan::ToProto(record.cuboid, "map");
  area.set_kind(record.kind == UncertaintyKind::kPosition ? v1::UNCERTAINTY_KIND_POSITION
                                                           : v1::UNCERTAINTY_KIND_DETECTION);
  area.set_confidence(record.confidence);
  return area;
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrCat("cannot read '", path, "'"));
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// The warehouse part of a resource name: "warehouses/w" of "warehouses/w/sessions/s".
std::string ParentOf(const std::string& session_name) {
  const size_t sessions = session_name.find("/sessions/");
  return sessions == std::string::npos ? session_name : session_name.substr(0, sessions);
}

}  // namespace

absl::StatusOr<v1::InventoryMappingOptions> ResolveInventoryMappingOptions(v1::InventoryMappingOptions options) {
  *options.mutable_server() = WithServerDefaults(options.server());
  if (absl::Status status = ValidateServerOptions(options.server(), "server"); !status.ok()) return status;
  if (options.database_path().empty()) options.set_database_path(kDefaultDatabase);
  if (options.detector().empty()) options.set_detector(kDefaultDetector);
  if (!options.has_tracking_threshold()) options.set_tracking_threshold(kDefaultTrackingThreshold);
  if (!options.has_detection_threshold()) options.set_detection_threshold(kDefaultDetectionThreshold);
  if (options.position_preset().empty()) options.set_position_preset("high");
  if (!(options.tracking_threshold() >= 0 && options.tracking_threshold() < 1)) {
    return absl::InvalidArgumentError("tracking_threshold: Tt must be in [0, 1); 0 runs without a tracker");
  }
  if (!(options.detection_threshold() > 0 && options.detection_threshold() <= 1)) {
    return absl::InvalidArgumentError("detection_threshold: Td must be in (0, 1]");
  }
  if (options.position_preset() != "high" && options.position_preset() != "low") {
    return absl::InvalidArgumentError(
        absl::StrCat("position_preset: '", options.position_preset(), "' must be high or low"));
  }
  if (absl::StatusOr<detection::DetectorOptions> detector = detection::ParseDetectorSpec(options.detector());
      !detector.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("detector: ", detector.status().message()));
  }
  if (!options.sensing_address().empty() && !IsHostPort(options.sensing_address())) {
    return absl::InvalidArgumentError(
        absl::StrCat("sensing_address: '", options.sensing_address(), "' must be host:port or empty"));
  }
  if (!options.layout_path().empty() && options.layout_warehouse().empty()) {
    return absl::InvalidArgumentError("layout_warehouse: required with layout_path, e.g. \"warehouses/main\"");
  }
  return options;
}

absl::StatusOr<std::unique_ptr<InventoryMappingService>> InventoryMappingService::Create(
    const v1::InventoryMappingOptions& options) {
  // The detector first, so that a bad one fails before a database file is created for nothing.
  absl::StatusOr<detection::DetectorOptions> detector = detection::ParseDetectorSpec(options.detector());
  if (!detector.ok()) return detector.status();
  if (absl::StatusOr<std::unique_ptr<detection::BoxDetector>> probe = detection::CreateDetector(*detector); !probe.ok()) {
    return probe.status();
  }
  absl::StatusOr<std::unique_ptr<InventoryStore>> store = InventoryStore::Open(options.database_path());
  if (!store.ok()) return store.status();
  if (!options.layout_path().empty()) {
    absl::StatusOr<std::string> text = ReadFile(options.layout_path());
    if (!text.ok()) return text.status();
    const bool csv = options.layout_path().size() > 4 &&
                     options.layout_path().compare(options.layout_path().size() - 4, 4, ".csv") == 0;
    absl::StatusOr<size_t> imported = csv ? (*store)->ImportLayoutCsv(options.layout_warehouse(), *text)
                                          : (*store)->ImportLayoutJson(options.layout_warehouse(), *text);
    if (!imported.ok()) return imported.status();
    spdlog::info("imported {} locations into {}", *imported, options.layout_warehouse());
  }
  std::unique_ptr<InventoryMappingService> service(new InventoryMappingService(options, std::move(*store)));
  absl::StatusOr<std::vector<SessionRecord>> open = service->store_->ListOpenSessions();
  if (!open.ok()) return open.status();
  if (!open->empty()) {
    const SessionRecord& newest = open->back();
    if (absl::Status status = service->Activate(newest); !status.ok()) return status;
    spdlog::info("resumed open session {} ({} items)", newest.name, newest.counted_items);
  }
  return service;
}

InventoryMappingService::InventoryMappingService(v1::InventoryMappingOptions options,
                                                 std::unique_ptr<InventoryStore> store)
    : options_(std::move(options)), store_(std::move(store)) {}

InventoryMappingService::~InventoryMappingService() { Shutdown(); }

absl::Status InventoryMappingService::Activate(const SessionRecord& record) {
  PipelineOptions pipeline_options;
  pipeline_options.map.tracking_threshold = options_.tracking_threshold();
  pipeline_options.map.detection_threshold = options_.detection_threshold();
  pipeline_options.map.position =
      options_.position_preset() == "low" ? mapping::LowPositionThresholds() : mapping::HighPositionThresholds();
  absl::StatusOr<detection::DetectorOptions> detector_options = detection::ParseDetectorSpec(options_.detector());
  if (!detector_options.ok()) return detector_options.status();
  absl::StatusOr<std::unique_ptr<detection::BoxDetector>> detector = detection::CreateDetector(*detector_options);
  if (!detector.ok()) return detector.status();
  absl::StatusOr<std::unique_ptr<InventoryPipeline>> pipeline =
      InventoryPipeline::Create(pipeline_options, std::move(*detector));
  if (!pipeline.ok()) return pipeline.status();
  // Restore the map of a resumed session so revisits merge instead of counting again.
  absl::StatusOr<std::vector<mapping::MapObject>> objects = LoadSessionMap(*store_, record.name);
  if (!objects.ok()) return objects.status();
  // Also with no object left: the ids of deleted objects are not given again.
  if (absl::Status status = (*pipeline)->mutable_map()->Restore(
          *std::move(objects), mapping::NextMapIds{record.next_item_id, record.next_area_id});
      !status.ok()) {
    return status;
  }
  std::optional<mapping::RackFaceCoverage> coverage;
  std::optional<LocationIndex> locations;
  absl::StatusOr<WarehouseLayout> layout = store_->GetLayout(ParentOf(record.name));
  if (layout.ok() && !layout->locations.empty()) locations.emplace(layout->locations);
  if (layout.ok() && !layout->racks.empty()) {
    std::vector<Cuboid> footprints;
    for (const LayoutRack& rack : layout->racks) footprints.push_back(rack.footprint);
    absl::StatusOr<mapping::RackFaceCoverage> created =
        mapping::RackFaceCoverage::Create(footprints, mapping::FaceCoverageOptions{});
    if (!created.ok()) return created.status();
    coverage = std::move(*created);
  }
  std::lock_guard<std::mutex> lock(session_mutex_);
  active_ = std::make_unique<ActiveSession>(ActiveSession{record, std::move(*pipeline), std::move(coverage),
                                                          FrameBatchWriter(store_.get(), record.name,
                                                                           kMaxPendingFrameBatches),
                                                          std::move(locations)});
  std::lock_guard<std::mutex> progress_lock(progress_mutex_);
  progress_ = Progress{record.name, 0, 0.0};
  return absl::OkStatus();
}

v1::Session InventoryMappingService::SessionWithProgress(const SessionRecord& record) const {
  v1::Session session = ToProto(record);
  std::lock_guard<std::mutex> lock(progress_mutex_);
  if (progress_.session == record.name) {
    session.set_frames_mapped(progress_.frames_mapped);
    session.set_face_coverage(progress_.face_coverage);
  }
  return session;
}

void InventoryMappingService::Start() {
  if (options_.sensing_address().empty()) {
    spdlog::warn("no sensing_address: no frame will be mapped (sessions and queries still work)");
    return;
  }
  FrameSubscriber::Options subscriber;
  subscriber.address = options_.sensing_address();
  // Mapping is slower than the camera; only the newest frames matter, the rest are dropped and counted.
  subscriber.queue_frames = 2;
  sensing_ = std::make_unique<FrameSubscriber>(subscriber, [this](const v1::Frame& frame, uint64_t) { OnFrame(frame); });
  sensing_->Start();
}

void InventoryMappingService::Shutdown() {
  if (stopping_.exchange(true)) return;
  if (sensing_) sensing_->Stop();
  {
    // Batches the store refused for a while (its write lock held elsewhere, a full disk, an I/O error) get a
    // last try; what it still refuses is lost with the process, and the log says how much (until 2026-12-25 they
    // were lost without a word; found in review).
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (active_ != nullptr && active_->writer.pending() > 0) {
      const size_t kept = active_->writer.pending();
      if (absl::Status flushed = active_->writer.Flush(); flushed.ok()) {
        spdlog::info("stored the {} kept frame batch(es) of session {} before shutting down", kept,
                     active_->record.name);
      } else {
        spdlog::error("shutting down with {} frame batch(es) of session {} that the store refuses ({}): they are "
                      "lost; the resumed session will lack their changes",
                      active_->writer.pending(), active_->record.name, flushed.ToString());
      }
    }
  }
  // Taken once so that no stream is between testing stopping_ and waiting when the notification goes out.
  { std::lock_guard<std::mutex> lock(watch_mutex_); }
  changed_.notify_all();
}

void InventoryMappingService::OnFrame(const v1::Frame& frame) {
  if (!frame.has_image() || !frame.has_cloud() || !frame.has_pose() || !frame.has_camera()) return;
  std::lock_guard<std::mutex> lock(session_mutex_);
  if (active_ == nullptr) return;
  const std::vector<std::string>& fleet = active_->record.vehicle_ids;
  if (!fleet.empty() && std::find(fleet.begin(), fleet.end(), frame.vehicle_id()) == fleet.end()) return;
  PipelineFrame input;
  input.vehicle_id = frame.vehicle_id();
  input.stamp_ns = frame.stamp_ns();
  absl::StatusOr<cv::Mat> image = DecodeImage(frame.image());
  absl::StatusOr<PointCloud> cloud = DecodeCloud(frame.cloud());
  absl::StatusOr<Rigid3> pose = FromProto(frame.pose().pose());
  absl::StatusOr<Rigid3> vehicle_from_camera = FromProto(frame.camera().vehicle_from_camera());
  if (!image.ok() || !cloud.ok() || !pose.ok() || !vehicle_from_camera.ok()) {
    static EveryNthEvent undecodable(kPerFrameLinesEvery);
    if (uint64_t n = 0; undecodable.Count(&n)) {
      spdlog::warn("frame {} of {} cannot be mapped: it does not decode ({} so far)", frame.sequence(),
                   frame.vehicle_id(), n);
    }
    return;
  }
  input.bgr = std::move(*image);
  input.cloud_vehicle = std::move(*cloud);
  input.world_from_vehicle = *pose;
  input.vehicle_from_camera = *vehicle_from_camera;
  input.intrinsics = depth::PinholeIntrinsics{frame.camera().fx(), frame.camera().fy(), frame.camera().cx(),
                                              frame.camera().cy(), static_cast<int>(frame.camera().width()),
                                              static_cast<int>(frame.camera().height())};
  absl::StatusOr<PipelineResult> result = active_->pipeline->Process(input);
  if (!result.ok()) {
    static EveryNthEvent refused(kPerFrameLinesEvery);
    if (uint64_t n = 0; refused.Count(&n)) {
      spdlog::warn("frame {} of {} ({} refused so far): {}", frame.sequence(), frame.vehicle_id(), n,
                   result.status().ToString());
    }
    return;
  }
  const FrameBatch batch = active_->pipeline->ToBatch(result->update, input);
  if (absl::Status status = active_->writer.Write(batch); !status.ok()) {
    // The map has the frame's changes either way; a kept batch reaches the store with a later frame.
    static EveryNthEvent unstored(kPerFrameLinesEvery);
    if (uint64_t n = 0; unstored.Count(&n)) {
      spdlog::error("cannot store frame {} of {} yet ({} batch(es) kept, {} dropped, {} such frames): {}",
                    frame.sequence(), frame.vehicle_id(), active_->writer.pending(), active_->writer.dropped(), n,
                    status.ToString());
    }
  }
  ++frames_mapped_;
  if (active_->coverage.has_value()) {
    active_->coverage->Observe(input.world_from_vehicle * input.vehicle_from_camera, input.intrinsics);
  }
  {
    std::lock_guard<std::mutex> progress_lock(progress_mutex_);
    ++progress_.frames_mapped;
    progress_.face_coverage = active_->coverage.has_value() ? active_->coverage->coverage() : 0.0;
  }
  std::vector<v1::WatchInventoryResponse> changes;
  const uint64_t counted = static_cast<uint64_t>(active_->pipeline->map().certain_count());
  for (const ItemRecord& item : batch.upsert_items) {
    v1::WatchInventoryResponse change;
    const bool added = std::find(result->update.added_ids.begin(), result->update.added_ids.end(), item.object_id) !=
                       result->update.added_ids.end();
    change.set_change(added ? v1::INVENTORY_CHANGE_ITEM_ADDED : v1::INVENTORY_CHANGE_ITEM_UPDATED);
    ItemRecord located = item;
    if (active_->locations.has_value()) {
      if (const LayoutLocation* location = active_->locations->Find(item.cuboid.center_m)) {
        located.location_code = location->location_code;
        located.rack = location->rack;
        located.zone = location->zone;
      }
    }
    *change.mutable_item() = ToProto(located);
    change.mutable_item()->set_name(absl::StrCat(active_->record.name, "/items/", item.object_id));
    change.set_counted_items(counted);
    changes.push_back(std::move(change));
  }
  for (int64_t id : batch.delete_item_ids) {
    v1::WatchInventoryResponse change;
    change.set_change(v1::INVENTORY_CHANGE_ITEM_REMOVED);
    change.mutable_item()->set_name(absl::StrCat(active_->record.name, "/items/", id));
    change.set_counted_items(counted);
    changes.push_back(std::move(change));
  }
  for (const UncertainAreaRecord& area : batch.upsert_uncertain_areas) {
    v1::WatchInventoryResponse change;
    change.set_change(v1::INVENTORY_CHANGE_UNCERTAIN_ADDED);
    *change.mutable_area() = ToProto(area);
    change.set_counted_items(counted);
    changes.push_back(std::move(change));
  }
  for (int64_t id : batch.delete_uncertain_area_ids) {
    v1::WatchInventoryResponse change;
    change.set_change(v1::INVENTORY_CHANGE_UNCERTAIN_REMOVED);
    change.mutable_area()->set_name(absl::StrCat(active_->record.name, "/uncertainAreas/", id));
    change.set_counted_items(counted);
    changes.push_back(std::move(change));
  }
  Publish(active_->record.name, std::move(changes));
}

void InventoryMappingService::Publish(const std::string& session, std::vector<v1::WatchInventoryResponse> changes) {
  {
    std::lock_guard<std::mutex> lock(watch_mutex_);
    ++change_version_;
    for (Watcher& watcher : watchers_) {
      if (watcher.session != session) continue;
      for (const auto& change : changes) {
        if (watcher.queue.size() >= kWatcherQueueLimit) {
          watcher.queue.pop_front();
          ++watcher.dropped;
        }
        watcher.queue.push_back(change);
      }
    }
  }
  changed_.notify_all();
}

grpc::Status InventoryMappingService::StartSession(grpc::ServerContext*, const v1::StartSessionRequest* request,
                                                   v1::StartSessionResponse* response) {
  const std::vector<std::string> vehicles(request->vehicle_ids().begin(), request->vehicle_ids().end());
  // A malformed request is told what is wrong with it, not to end the session being mapped first.
  if (absl::Status valid = InventoryStore::ValidateStartSession(request->parent(), request->zone(), vehicles);
      !valid.ok()) {
    return ToGrpcStatus(valid);
  }
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  {
    // One service maps one session: the frames go to it. Replacing it would stop mapping it while it stays
    // open, and lose the frame batches the store had refused for a while.
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (active_ != nullptr) {
      return grpc::Status(grpc::FAILED_PRECONDITION,
                          absl::StrCat("session ", active_->record.name,
                                       active_->record.zone.empty() ? std::string()
                                                                    : absl::StrCat(" (zone ", active_->record.zone, ")"),
                                       " is being mapped; end it before starting another, this service maps one "
                                       "session at a time"));
    }
  }
  absl::StatusOr<SessionRecord> record = store_->StartSession(request->parent(), request->zone(), vehicles);
  if (!record.ok()) return ToGrpcStatus(record.status());
  if (absl::Status status = Activate(*record); !status.ok()) {
    // Nothing would map the session: end it rather than leave an open session that blocks the next start.
    (void)store_->EndSession(record->name);
    return ToGrpcStatus(status);
  }
  spdlog::info("started session {} for {} vehicle(s)", record->name, vehicles.size());
  *response->mutable_session() = SessionWithProgress(*record);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::GetSession(grpc::ServerContext*, const v1::GetSessionRequest* request,
                                                 v1::GetSessionResponse* response) {
  absl::StatusOr<SessionRecord> record = store_->GetSession(request->name());
  if (!record.ok()) return ToGrpcStatus(record.status());
  *response->mutable_session() = SessionWithProgress(*record);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::ListSessions(grpc::ServerContext*, const v1::ListSessionsRequest* request,
                                                   v1::ListSessionsResponse* response) {
  absl::StatusOr<Page<SessionRecord>> page =
      store_->ListSessions(request->parent(), request->page_size(), request->page_token());
  if (!page.ok()) return ToGrpcStatus(page.status());
  for (const SessionRecord& record : page->entries) *response->add_sessions() = SessionWithProgress(record);
  response->set_next_page_token(page->next_page_token);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::DeleteSession(grpc::ServerContext*, const v1::DeleteSessionRequest* request,
                                                    v1::DeleteSessionResponse*) {
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  return ToGrpcStatus(store_->DeleteSession(request->name()));
}

grpc::Status InventoryMappingService::EndSession(grpc::ServerContext*, const v1::EndSessionRequest* request,
                                                 v1::EndSessionResponse* response) {
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  absl::StatusOr<SessionRecord> record;
  {
    // Held until the session is no longer mapped, so no frame batch can be kept in between and then lost.
    std::lock_guard<std::mutex> lock(session_mutex_);
    const bool mapped = active_ != nullptr && active_->record.name == request->name();
    // What the store refused for a while goes in before the session ends; afterwards it would be refused.
    if (mapped && active_->writer.pending() > 0) {
      if (absl::Status flushed = active_->writer.Flush(); !flushed.ok()) {
        // A batch the store refuses for good is dropped by the writer; only a passing refusal is worth a retry.
        if (!absl::IsUnavailable(flushed) && !absl::IsResourceExhausted(flushed)) return ToGrpcStatus(flushed);
        return grpc::Status(grpc::UNAVAILABLE,
                            absl::StrCat("session ", request->name(), " still has ", active_->writer.pending(),
                                         " frame batch(es) the store refuses (", flushed.message(),
                                         "); it stays open so that they are not lost; retry EndSession"));
      }
    }
    record = store_->EndSession(request->name());
    if (!record.ok()) return ToGrpcStatus(record.status());
    if (mapped) active_.reset();
  }
  v1::WatchInventoryResponse ended;
  ended.set_change(v1::INVENTORY_CHANGE_SESSION_ENDED);
  ended.set_counted_items(record->counted_items);
  Publish(request->name(), {ended});
  // The final progress goes out with the ended session once, then the session no longer reports any.
  *response->mutable_session() = SessionWithProgress(*record);
  {
    std::lock_guard<std::mutex> progress_lock(progress_mutex_);
    if (progress_.session == request->name()) progress_ = Progress{};
  }
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::CountItems(grpc::ServerContext*, const v1::CountItemsRequest* request,
                                                 v1::CountItemsResponse* response) {
  GroupBy group_by = GroupBy::kNone;
  switch (request->group_by()) {
    case v1::GROUP_BY_UNSPECIFIED:
    case v1::GROUP_BY_NONE: group_by = GroupBy::kNone; break;
    case v1::GROUP_BY_ZONE: group_by = GroupBy::kZone; break;
    case v1::GROUP_BY_RACK: group_by = GroupBy::kRack; break;
    case v1::GROUP_BY_LOCATION: group_by = GroupBy::kLocation; break;
    default: return grpc::Status(grpc::INVALID_ARGUMENT, "group_by must be NONE, ZONE, RACK or LOCATION");
  }
  absl::StatusOr<CountResult> result = store_->CountItems(request->session(), group_by, request->filter());
  if (!result.ok()) return ToGrpcStatus(result.status());
  for (const ItemCount& count : result->counts) {
    v1::ItemCount* out = response->add_counts();
    out->set_key(count.key);
    out->set_count(count.count);
  }
  response->set_total(result->total);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::ListItems(grpc::ServerContext*, const v1::ListItemsRequest* request,
                                                v1::ListItemsResponse* response) {
  absl::StatusOr<Page<ItemRecord>> page =
      store_->ListItems(request->session(), request->filter(), request->page_size(), request->page_token());
  if (!page.ok()) return ToGrpcStatus(page.status());
  for (const ItemRecord& item : page->entries) *response->add_items() = ToProto(item);
  response->set_next_page_token(page->next_page_token);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::ListUncertainAreas(grpc::ServerContext*,
                                                         const v1::ListUncertainAreasRequest* request,
                                                         v1::ListUncertainAreasResponse* response) {
  absl::StatusOr<Page<UncertainAreaRecord>> page =
      store_->ListUncertainAreas(request->session(), request->page_size(), request->page_token());
  if (!page.ok()) return ToGrpcStatus(page.status());
  for (const UncertainAreaRecord& area : page->entries) *response->add_areas() = ToProto(area);
  response->set_next_page_token(page->next_page_token);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::ImportExpectedCounts(grpc::ServerContext*,
                                                           const v1::ImportExpectedCountsRequest* request,
                                                           v1::ImportExpectedCountsResponse* response) {
  absl::StatusOr<size_t> stored = store_->ImportExpectedCountsCsv(request->warehouse(), request->expected_counts_csv());
  if (!stored.ok()) return ToGrpcStatus(stored.status());
  response->set_locations(static_cast<uint32_t>(*stored));
  spdlog::info("stored the expected counts of {} location(s) for {}", *stored, request->warehouse());
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::GetDiscrepancies(grpc::ServerContext*, const v1::GetDiscrepanciesRequest* request,
                                                       v1::GetDiscrepanciesResponse* response) {
  absl::StatusOr<std::vector<Discrepancy>> result =
      store_->GetDiscrepancies(request->session(), request->expected_counts_csv());
  if (!result.ok()) return ToGrpcStatus(result.status());
  for (const Discrepancy& d : *result) {
    v1::Discrepancy* out = response->add_discrepancies();
    out->set_location_code(d.location_code);
    out->set_expected(d.expected);
    out->set_counted(d.counted);
  }
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::WatchInventory(grpc::ServerContext* context,
                                                     const v1::WatchInventoryRequest* request,
                                                     grpc::ServerWriter<v1::WatchInventoryResponse>* writer) {
  // The watcher is registered before the session's state is read, so an end that comes in between is either
  // seen here or queued for the watcher, never lost.
  std::list<Watcher>::iterator watcher;
  {
    std::lock_guard<std::mutex> lock(watch_mutex_);
    watcher = watchers_.insert(watchers_.end(), Watcher{request->session(), {}, 0});
  }
  auto unregister = [&] {
    std::lock_guard<std::mutex> lock(watch_mutex_);
    watchers_.erase(watcher);
  };
  absl::StatusOr<SessionRecord> record = store_->GetSession(request->session());
  if (!record.ok()) {
    unregister();
    return ToGrpcStatus(record.status());
  }
  if (record->state != SessionState::kOpen) {
    unregister();
    return grpc::Status(grpc::FAILED_PRECONDITION, absl::StrCat("session ", record->name, " has ended; nothing to watch"));
  }
  writer->SendInitialMetadata();
  bool ended = false;
  while (!context->IsCancelled() && !stopping_ && !ended) {
    std::deque<v1::WatchInventoryResponse> batch;
    {
      std::unique_lock<std::mutex> lock(watch_mutex_);
      changed_.wait_for(lock, std::chrono::milliseconds(200), [&] { return !watcher->queue.empty() || stopping_; });
      batch.swap(watcher->queue);
    }
    for (const auto& change : batch) {
      if (!writer->Write(change)) {
        ended = true;
        break;
      }
      if (change.change() == v1::INVENTORY_CHANGE_SESSION_ENDED) ended = true;
    }
  }
  unregister();
  // Not OK: the session is still open, and a watcher told "done" would stop watching it.
  if (stopping_ && !ended) return grpc::Status(grpc::UNAVAILABLE, kShuttingDownMessage);
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::ExportSession(grpc::ServerContext*, const v1::ExportSessionRequest* request,
                                                    v1::ExportSessionResponse* response) {
  ExportFormat format = ExportFormat::kCsv;
  if (request->format() == v1::EXPORT_FORMAT_JSON) {
    format = ExportFormat::kJson;
  } else if (request->format() != v1::EXPORT_FORMAT_CSV && request->format() != v1::EXPORT_FORMAT_UNSPECIFIED) {
    return grpc::Status(grpc::INVALID_ARGUMENT, "format must be CSV or JSON");
  }
  absl::StatusOr<std::string> content = store_->ExportSession(request->session(), format);
  if (!content.ok()) return ToGrpcStatus(content.status());
  response->set_content(*content);
  response->set_mime_type(format == ExportFormat::kJson ? "application/json" : "text/csv");
  return grpc::Status::OK;
}

grpc::Status InventoryMappingService::RenderMap(grpc::ServerContext*, const v1::RenderMapRequest* request,
                                                v1::RenderMapResponse* response) {
  absl::StatusOr<SessionRecord> record = store_->GetSession(request->session());
  if (!record.ok()) return ToGrpcStatus(record.status());
  MapRenderInput input;
  // A map without some of its parts would look like a map of fewer racks, boxes or areas: a read error fails
  // the call.
  absl::StatusOr<WarehouseLayout> layout = store_->GetLayout(ParentOf(record->name));
  if (!layout.ok()) return ToGrpcStatus(layout.status());
  input.layout = std::move(*layout);
  std::string token;
  do {
    absl::StatusOr<Page<ItemRecord>> page = store_->ListItems(record->name, "", 1000, token);
    if (!page.ok()) return ToGrpcStatus(page.status());
    input.items.insert(input.items.end(), page->entries.begin(), page->entries.end());
    token = page->next_page_token;
  } while (!token.empty());
  absl::StatusOr<std::vector<UncertainAreaRecord>> areas = ListAllUncertainAreas(*store_, record->name);
  if (!areas.ok()) return ToGrpcStatus(areas.status());
  input.uncertain = std::move(*areas);
  absl::StatusOr<std::vector<PoseSample>> poses = store_->GetTrajectories(record->name);
  if (!poses.ok()) return ToGrpcStatus(poses.status());
  input.poses = std::move(*poses);
  absl::StatusOr<std::string> png =
      RenderMapPng(input, request->pixels_per_metre() == 0 ? kDefaultPixelsPerMetre : request->pixels_per_metre());
  if (!png.ok()) return ToGrpcStatus(png.status());
  response->set_png(std::move(*png));
  return grpc::Status::OK;
}

absl::StatusOr<std::vector<v1::UncertainArea>> InventoryMappingService::UncertainSnapshot(
    const std::string& session_name) {
  absl::StatusOr<std::vector<UncertainAreaRecord>> records = ListAllUncertainAreas(*store_, session_name);
  if (!records.ok()) return records.status();
  std::vector<v1::UncertainArea> areas;
  for (const UncertainAreaRecord& area : *records) areas.push_back(ToProto(area));
  return areas;
}

grpc::Status InventoryMappingService::StreamUncertainAreas(grpc::ServerContext* context,
                                                           const v1::StreamUncertainAreasRequest* request,
                                                           grpc::ServerWriter<v1::StreamUncertainAreasResponse>* writer) {
  // A named session must be open, as for WatchInventory; the stream ends (OK) once it has ended. Until
  // 2026-12-25 an ended session's stream stayed open until the client's deadline (found in review).
  const auto named_session_ended = [this, &request]() -> absl::StatusOr<bool> {
    absl::StatusOr<SessionRecord> record = store_->GetSession(request->session());
    if (!record.ok()) return record.status();
    return record->state != SessionState::kOpen;
  };
  if (!request->session().empty()) {
    absl::StatusOr<bool> ended = named_session_ended();
    if (!ended.ok()) return ToGrpcStatus(ended.status());
    if (*ended) {
      return grpc::Status(grpc::FAILED_PRECONDITION,
                          absl::StrCat("session ", request->session(), " has ended; its uncertain areas no longer change"));
    }
  }
  uint64_t sent_version = ~uint64_t{0};
  // After a failed read of the areas the stream retries when they change again or after retry_delay, which
  // doubles up to kMaxReadRetryDelay; until 2026-12-25 it retried at once, for ever (a store that kept failing
  // made it spin on a core and log tens of thousands of lines a second; found in review).
  bool last_read_failed = false;
  uint64_t failed_version = 0;
  std::chrono::milliseconds retry_delay = kFirstReadRetryDelay;
  EveryNthEvent read_failures(kReadFailureLogEvery);
  while (!context->IsCancelled() && !stopping_) {
    uint64_t version = 0;
    {
      std::unique_lock<std::mutex> lock(watch_mutex_);
      if (last_read_failed) {
        changed_.wait_for(lock, retry_delay, [&] { return change_version_ != failed_version || stopping_; });
      } else {
        changed_.wait_for(lock, std::chrono::milliseconds(500),
                          [&] { return change_version_ != sent_version || stopping_; });
      }
      version = change_version_;
    }
    if (stopping_) break;
    if (!last_read_failed && version == sent_version) continue;
    std::string session = request->session();
    if (session.empty()) {
      // The active session's name, from the progress record: session_mutex_ is held while a frame is mapped
      // and its batch written, which can take seconds when the database is busy.
      std::lock_guard<std::mutex> lock(progress_mutex_);
      session = progress_.session;
    }
    v1::StreamUncertainAreasResponse response;
    if (!session.empty()) {
      absl::StatusOr<std::vector<v1::UncertainArea>> areas = UncertainSnapshot(session);
      if (!areas.ok()) {
        // Not sent as "no areas": navigation would stop looking at them.
        uint64_t failures = 0;
        if (read_failures.Count(&failures)) {
          spdlog::warn("cannot read the uncertain areas of {} ({} failed reads so far; retrying in up to {} ms): {}",
                       session, failures, kMaxReadRetryDelay.count(), areas.status().ToString());
        }
        retry_delay = last_read_failed ? std::min(2 * retry_delay, kMaxReadRetryDelay) : kFirstReadRetryDelay;
        last_read_failed = true;
        failed_version = version;
        if (!request->session().empty()) {
          absl::StatusOr<bool> ended = named_session_ended();
          if (ended.ok() && *ended) return grpc::Status::OK;
        }
        continue;
      }
      for (v1::UncertainArea& area : *areas) *response.add_areas() = std::move(area);
    }
    last_read_failed = false;
    if (!writer->Write(response)) break;
    sent_version = version;
    if (!request->session().empty()) {
      absl::StatusOr<bool> ended = named_session_ended();
      if (ended.ok() && *ended) return grpc::Status::OK;
    }
  }
  if (stopping_) return grpc::Status(grpc::UNAVAILABLE, kShuttingDownMessage);
  return grpc::Status::OK;
}

}  // namespace rackscan::inventory
