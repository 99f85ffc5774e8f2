#include "services/inventory_mapping/pipeline/inventory_pipeline.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/clock_restart.h"

namespace rackscan::inventory {
namespace {

// A ByteTrack new track needs a score above this much over the high/low split.
constexpr float kNewTrackMarginOverSplit = 0.1f;
// A trajectory sample every this far, this much turn or this long, whichever comes first (ToBatch).
constexpr double kPoseSampleSpacingM = 0.25;
constexpr double kPoseSampleTurnRad = 0.1;
constexpr absl::Duration kPoseSampleInterval = absl::Seconds(1);

absl::Time FromStampNs(int64_t stamp_ns) { return absl::FromUnixNanos(stamp_ns); }

}  // namespace

absl::StatusOr<std::unique_ptr<InventoryPipeline>> InventoryPipeline::Create(
    const PipelineOptions& options, std::unique_ptr<detection::BoxDetector> detector) {
  if (absl::Status status = depth::ValidateLidarDepthOptions(options.depth); !status.ok()) return status;
  if (absl::Status status = depth::ValidateDepthCropOptions(options.crop); !status.ok()) return status;
  if (!(options.map.tracking_threshold >= 0 && options.map.tracking_threshold < 1)) {
    return absl::InvalidArgumentError("tracking threshold Tt must be in [0, 1)");
  }
  absl::StatusOr<std::unique_ptr<mapping::MapCreator>> map = mapping::MapCreator::Create(options.map);
  if (!map.ok()) return map.status();
  return std::unique_ptr<InventoryPipeline>(new InventoryPipeline(options, std::move(detector), std::move(*map)));
}

InventoryPipeline::InventoryPipeline(PipelineOptions options, std::unique_ptr<detection::BoxDetector> detector,
                                     std::unique_ptr<mapping::MapCreator> map)
    : options_(std::move(options)), detector_(std::move(detector)), map_(std::move(map)) {}

absl::StatusOr<PipelineResult> InventoryPipeline::Process(const PipelineFrame& frame,
                                                         const std::vector<detection::Detection>* detections) {
  if (frame.bgr.empty()) return absl::InvalidArgumentError("frame has no image");
  if (frame.vehicle_id.empty()) return absl::InvalidArgumentError("frame has no vehicle id");
  // Everything that can refuse the frame is checked before the tracker sees it: a refused frame must leave no
  // trace (a track born in it was confirmed by the next frame).
  if (frame.bgr.cols != frame.intrinsics.width_px || frame.bgr.rows != frame.intrinsics.height_px) {
    return absl::InvalidArgumentError(absl::StrCat("the image is ", frame.bgr.cols, " x ", frame.bgr.rows,
                                                   " pixels, the camera model ", frame.intrinsics.width_px, " x ",
                                                   frame.intrinsics.height_px));
  }
  if (!IsFiniteRigid(frame.world_from_vehicle) || !IsFiniteRigid(frame.vehicle_from_camera)) {
    return absl::InvalidArgumentError("world_from_vehicle and vehicle_from_camera must be finite rigid transforms");
  }
  VehicleState& vehicle = vehicles_[frame.vehicle_id];
  // A clock restart, as sensing admits it, goes on from the new stamp; the tracker counts frames, not time, so
  // its tracks simply end unless the new frames continue them (until 2026-12-25 every later frame of the
  // vehicle was refused for the rest of the session; found in review).
  const bool clock_restart = vehicle.frames > 0 && IsClockRestart(frame.stamp_ns, vehicle.last_stamp_ns);
  if (vehicle.frames > 0 && !clock_restart && frame.stamp_ns <= vehicle.last_stamp_ns) {
    return absl::InvalidArgumentError(absl::StrCat("frame of ", frame.vehicle_id, " at ", frame.stamp_ns,
                                                   " ns is not after its previous one at ", vehicle.last_stamp_ns,
                                                   " ns; frames must come in time order"));
  }
  // The projector checks the camera model; it is made before the detector runs, and its time is counted in
  // map_ms with the rest of the depth step.
  const auto projector_start = std::chrono::steady_clock::now();
  depth::LidarDepthOptions depth_options = options_.depth;
  depth_options.list_visible_returns = options_.track_cloud == TrackCloudSource::kVisibleReturns;
  absl::StatusOr<std::unique_ptr<depth::LidarDepthProjector>> projector =
      depth::LidarDepthProjector::Create(frame.intrinsics, frame.vehicle_from_camera.inverse(), depth_options);
  if (!projector.ok()) return projector.status();
  const auto projector_time = std::chrono::steady_clock::now() - projector_start;
  PipelineResult result;
  if (detections != nullptr) {
    result.detections = *detections;
  } else {
    if (detector_ == nullptr) return absl::FailedPreconditionError("pipeline has no detector and no detections were given");
    absl::StatusOr<std::vector<detection::Detection>> detected = detector_->Detect(frame.bgr);
    if (!detected.ok()) return detected.status();
    result.detections = std::move(*detected);
  }
  const auto start = std::chrono::steady_clock::now();

  // Tracker (Tt), one per vehicle: ids are per vehicle, the map creator keys them by (vehicle, id).
  ++vehicle.frames;
  vehicle.last_stamp_ns = frame.stamp_ns;
  const double tt = options_.map.tracking_threshold;
  if (tt > 0 && vehicle.tracker == nullptr) {
    tracking::ByteTrackerOptions tracker_options = options_.tracker;
    tracker_options.track_thresh = static_cast<float>(tt);
    tracker_options.new_track_thresh = std::min(0.99f, static_cast<float>(tt) + kNewTrackMarginOverSplit);
    absl::StatusOr<std::unique_ptr<tracking::ByteTracker>> tracker = tracking::ByteTracker::Create(tracker_options);
    if (!tracker.ok()) return tracker.status();
    vehicle.tracker = std::move(*tracker);
  }
  if (vehicle.tracker != nullptr) {
    std::vector<tracking::Detection> tracker_input;
    tracker_input.reserve(result.detections.size());
    for (const detection::Detection& d : result.detections) {
      tracker_input.push_back({d.x_min, d.y_min, d.x_max, d.y_max, d.confidence, d.class_id});
    }
    absl::StatusOr<std::vector<tracking::Track>> tracks = vehicle.tracker->Update(tracker_input);
    if (!tracks.ok()) return tracks.status();
    for (const tracking::Track& track : *tracks) {
      if (track.state == tracking::TrackState::kTracked && track.last_frame == vehicle.tracker->frame_count()) {
        result.tracks.push_back(track);
      }
    }
  } else {
    for (const detection::Detection& d : result.detections) {
      tracking::Track track;
      track.id = vehicle.next_untracked_id++;
      track.x_min = d.x_min;
      track.y_min = d.y_min;
      track.x_max = d.x_max;
      track.y_max = d.y_max;
      track.score = d.confidence;
      track.state = tracking::TrackState::kTracked;
      result.tracks.push_back(track);
    }
  }

  // Depth from lidar, then one observation per track.
  mapping::FrameObservation observation;
  observation.vehicle_id = frame.vehicle_id;
  observation.stamp_ns = frame.stamp_ns;
  observation.world_from_vehicle = frame.world_from_vehicle;
  observation.world_from_camera = frame.world_from_vehicle * frame.vehicle_from_camera;
  observation.image_width = frame.intrinsics.width_px;
  observation.image_height = frame.intrinsics.height_px;
  if (!result.tracks.empty() && !frame.cloud_vehicle.empty()) {
    absl::StatusOr<depth::DepthImage> depth_image = (*projector)->Project(frame.cloud_vehicle);
    if (!depth_image.ok()) return depth_image.status();
    for (const tracking::Track& track : result.tracks) {
      mapping::TrackObservation track_observation;
      track_observation.track_id = track.id;
      track_observation.confidence = track.score;
      track_observation.x_min = track.x_min;
      track_observation.y_min = track.y_min;
      track_observation.x_max = track.x_max;
      track_observation.y_max = track.y_max;
      absl::StatusOr<depth::DepthCrop> crop = depth::CropDepth(
          depth_image->depth_m, depth::ImageBoxPx{track.x_min, track.y_min, track.x_max, track.y_max}, options_.crop);
      if (crop.ok() && options_.track_cloud == TrackCloudSource::kVisibleReturns) {
        track_observation.points_camera = depth::ReturnsInCrop(depth_image->visible_returns, *crop);
      } else if (crop.ok()) {
        absl::StatusOr<PointCloud> points = depth::BackProjectToCamera(*crop, frame.intrinsics);
        if (points.ok()) {
          track_observation.points_camera.reserve(points->size());
          for (const CloudPoint& p : points->points) track_observation.points_camera.emplace_back(p.x, p.y, p.z);
        }
      }
      observation.tracks.push_back(std::move(track_observation));
    }
  }
  absl::StatusOr<mapping::MapUpdate> update = map_->Update(observation);
  if (!update.ok()) return update.status();
  result.update = std::move(*update);
  result.map_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start + projector_time).count();
  return result;
}

FrameBatch InventoryPipeline::ToBatch(const mapping::MapUpdate& update, const PipelineFrame& frame) {
  FrameBatch batch;
  auto persist = [&](int64_t id) {
    const mapping::MapObject* object = map_->FindObject(id);
    if (object == nullptr) return;
    if (object->certain()) {
      ItemRecord item;
      item.object_id = object->id;
      item.cuboid = object->cuboid;
      item.confidence = object->confidence;
      item.observations = static_cast<uint32_t>(object->observations);
      item.first_seen = FromStampNs(object->first_stamp_ns);
      item.last_seen = FromStampNs(object->last_stamp_ns);
      item.vehicle_id = object->vehicle_ids.empty() ? frame.vehicle_id : object->vehicle_ids.front();
      batch.upsert_items.push_back(std::move(item));
      batch.object_points.push_back(ObjectPoints{object->id, options_.map.voxel_size_m, object->points_world});
    } else {
      UncertainAreaRecord area;
      area.area_id = object->id;
      area.cuboid = object->cuboid;
      area.kind = object->kind == mapping::UncertaintyKind::kPosition ? UncertaintyKind::kPosition
                                                                      : UncertaintyKind::kDetection;
      area.confidence = object->confidence;
      area.vehicle_id = frame.vehicle_id;
      area.last_seen = FromStampNs(object->last_stamp_ns);
      batch.upsert_uncertain_areas.push_back(std::move(area));
    }
  };
  for (int64_t id : update.added_ids) persist(id);
  for (int64_t id : update.updated_ids) persist(id);
  for (const mapping::RemovedObject& removed : update.removed) {
    (removed.id > 0 ? batch.delete_item_ids : batch.delete_uncertain_area_ids).push_back(removed.id);
  }
  const PoseSample sample{frame.vehicle_id, FromStampNs(frame.stamp_ns), ToPose2(frame.world_from_vehicle)};
  std::optional<PoseSample>& last = vehicles_[frame.vehicle_id].last_pose_sent;
  const bool worth_a_sample =
      !last.has_value() || std::hypot(sample.pose.x_m - last->pose.x_m, sample.pose.y_m - last->pose.y_m) >=
                               kPoseSampleSpacingM ||
      std::abs(WrapAngleRad(sample.pose.yaw_rad - last->pose.yaw_rad)) >= kPoseSampleTurnRad ||
      absl::AbsDuration(sample.stamp - last->stamp) >= kPoseSampleInterval;
  if (worth_a_sample) {
    batch.poses.push_back(sample);
    last = sample;
  }
  return batch;
}

}  // namespace rackscan::inventory
