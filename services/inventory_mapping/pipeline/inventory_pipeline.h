#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_PIPELINE_INVENTORY_PIPELINE_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_PIPELINE_INVENTORY_PIPELINE_H_

// Algorithm 1 of the inventory paper end to end for one count session, without gRPC: per frame of any
// vehicle, detector(I) -> tracker(Dets, Tt) (one ByteTrack per vehicle) -> project_pointcloud(L) (lidar
// depth image) -> per track: depth crop with padding, back-projection -> the shared MapCreator (filters,
// certainty, world frame, cuboid, overlap test, merge or add, uncertain-area bookkeeping). It also turns each
// MapUpdate into the store's FrameBatch. Not thread-safe: the caller serializes Process() calls.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "common/geometry.h"
#include "common/point_cloud.h"
#include "services/inventory_mapping/depth/depth_crop.h"
#include "services/inventory_mapping/depth/lidar_depth_projector.h"
#include "services/inventory_mapping/detection/detector.h"
#include "services/inventory_mapping/map/map_creator.h"
#include "services/inventory_mapping/store/inventory_types.h"
#include "services/inventory_mapping/tracking/byte_tracker.h"

namespace rackscan::inventory {

// What a track's point cloud is made of.
enum class TrackCloudSource {
  // One point per crop pixel with depth (BackProjectToCamera): each lidar return as often as its splatted
  // square covers pixels of the crop, about 12 times on the simulated route.
  kCropPixels,
  // One point per visible lidar return in the crop (ReturnsInCrop): about 12 times fewer points, so the map
  // update costs about a tenth; the map creator's point-count thresholds (min_points, min_inliers) then count
  // returns. Not the default: on the tuning seeds it gave more recall but less precision and more double
  // counts (docs/inventory_map_history.md, "The returns as the track's cloud").
  kVisibleReturns,
};

struct PipelineOptions {
  tracking::ByteTrackerOptions tracker;
  depth::LidarDepthOptions depth;
  depth::DepthCropOptions crop;
  TrackCloudSource track_cloud = TrackCloudSource::kCropPixels;
  // map.tracking_threshold is Tt: the tracker's high/low split; 0 runs without a tracker (fresh id per
  // detection), as the paper's "Tt = 0" ablation.
  mapping::MapCreatorOptions map;
};

// One decoded frame of one vehicle.
struct PipelineFrame {
  std::string vehicle_id;
  int64_t stamp_ns = 0;
  cv::Mat bgr;                  // CV_8UC3
  PointCloud cloud_vehicle;     // merged lidar, base_link
  Rigid3 world_from_vehicle = Rigid3::Identity();
  depth::PinholeIntrinsics intrinsics;
  Rigid3 vehicle_from_camera = Rigid3::Identity();
};

struct PipelineResult {
  std::vector<detection::Detection> detections;
  std::vector<tracking::Track> tracks;
  mapping::MapUpdate update;
  // Wall time of everything after the detector (tracker, depth, map creator), milliseconds.
  double map_ms = 0.0;
};

class InventoryPipeline {
 public:
  // `detector` may be null when every Process() call brings its own detections (evaluation oracles).
  static absl::StatusOr<std::unique_ptr<InventoryPipeline>> Create(const PipelineOptions& options,
                                                                   std::unique_ptr<detection::BoxDetector> detector);

  // Runs the whole of Algorithm 1 for one frame. `detections`, when given, replace the detector's output.
  // INVALID_ARGUMENT for an empty image, an unknown vehicle id format, bad camera parameters (an image of another
  // size than the camera model's), a pose that is no finite rigid transform, or a frame not after the vehicle's
  // previous one; a refused frame changes nothing, the tracker included.
  absl::StatusOr<PipelineResult> Process(const PipelineFrame& frame,
                                         const std::vector<detection::Detection>* detections = nullptr);

  // The store batch that persists `update` (objects added or merged with their points, removals) and the pose.
  // The batch carries the frame's pose sample only when the vehicle has moved 0.25 m or turned 0.1 rad since
  // the last one sent, or a second has passed: a trajectory of one sample per frame grew a session by about
  // 60 B per mapped frame and made RenderMap read it all (found in review).
  FrameBatch ToBatch(const mapping::MapUpdate& update, const PipelineFrame& frame);

  const mapping::MapCreator& map() const { return *map_; }
  mapping::MapCreator* mutable_map() { return map_.get(); }
  const PipelineOptions& options() const { return options_; }

 private:
  InventoryPipeline(PipelineOptions options, std::unique_ptr<detection::BoxDetector> detector,
                    std::unique_ptr<mapping::MapCreator> map);

  struct VehicleState {
    std::unique_ptr<tracking::ByteTracker> tracker;  // null when Tt = 0
    int64_t next_untracked_id = 1;
    int64_t frames = 0;         // frames of the vehicle processed
    int64_t last_stamp_ns = 0;  // of the last of them
    std::optional<PoseSample> last_pose_sent;  // the last pose sample a batch carried
  };

  PipelineOptions options_;
  std::unique_ptr<detection::BoxDetector> detector_;
  std::unique_ptr<mapping::MapCreator> map_;
  std::map<std::string, VehicleState> vehicles_;
};

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_PIPELINE_INVENTORY_PIPELINE_H_
