// rackscan-eval track: runs ByteTrack over a MOTChallenge detection file and writes MOTChallenge results,
// so standard tools (TrackEval, py-motmetrics) can score it (docs/EVAL.md).
//
//   rackscan-eval track --mot-det det.txt --out result.txt [--track-thresh 0.5] [--high-thresh 0.6]
//       [--match-thresh 0.8] [--track-buffer 30] [--frame-rate 30] [--association predicted|latest-update]
//       [--process-noise-scale 1] [--measurement-noise-scale 1] [--json]
//
// Every frame from 1 to the last frame in the file is fed to the tracker, frames without detections too.
// JSON: frames, tracks (distinct ids written), rows, detections, ms_per_frame (tracker time only), and the
// parameters used.

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "services/inventory_mapping/tracking/byte_tracker.h"
#include "services/inventory_mapping/tracking/mot_format.h"
#include "tests/eval/eval_args.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::tracking {
namespace {

// A float option as the short decimal it was written as (0.6f -> 0.6), for flag defaults and the JSON echo.
double AsDecimal(float value) {
  double decimal = 0.0;
  return absl::SimpleAtod(absl::StrCat(value), &decimal) ? decimal : static_cast<double>(value);
}

int Fail(const std::string& message) {
  std::cerr << "rackscan-eval track: " << message << "\n";
  return 1;
}

int RunTrackEval(const eval::EvalArgs& args) {
  const std::string det_path = args.GetString("mot-det", "");
  const std::string out_path = args.GetString("out", "");
  const bool json = args.GetBool("json");
  const std::string association = args.GetString("association", "predicted");
  ByteTrackerOptions options;
  absl::StatusOr<double> track_thresh = args.GetDouble("track-thresh", AsDecimal(options.track_thresh));
  absl::StatusOr<double> high_thresh = args.GetDouble("high-thresh", AsDecimal(options.new_track_thresh));
  absl::StatusOr<double> match_thresh = args.GetDouble("match-thresh", AsDecimal(options.match_thresh));
  absl::StatusOr<int64_t> track_buffer = args.GetInt("track-buffer", options.track_buffer);
  absl::StatusOr<int64_t> frame_rate = args.GetInt("frame-rate", options.frame_rate);
  absl::StatusOr<double> process_scale =
      args.GetDouble("process-noise-scale", AsDecimal(options.kalman.process_noise_scale));
  absl::StatusOr<double> measurement_scale =
      args.GetDouble("measurement-noise-scale", AsDecimal(options.kalman.measurement_noise_scale));
  if (auto status = args.Finish(); !status.ok()) return Fail(std::string(status.message()));
  for (const absl::Status& status :
       {track_thresh.status(), high_thresh.status(), match_thresh.status(), track_buffer.status(), frame_rate.status(),
        process_scale.status(), measurement_scale.status()}) {
    if (!status.ok()) return Fail(std::string(status.message()));
  }
  if (det_path.empty() || out_path.empty()) return Fail("--mot-det FILE and --out FILE are required");
  if (association != "predicted" && association != "latest-update") {
    return Fail("--association must be 'predicted' (ByteTrack paper) or 'latest-update' (ByteTrack C++ deploy), got '" +
                association + "'");
  }
  options.track_thresh = static_cast<float>(*track_thresh);
  options.new_track_thresh = static_cast<float>(*high_thresh);
  options.match_thresh = static_cast<float>(*match_thresh);
  options.track_buffer = static_cast<int>(*track_buffer);
  options.frame_rate = static_cast<int>(*frame_rate);
  options.kalman.process_noise_scale = static_cast<float>(*process_scale);
  options.kalman.measurement_noise_scale = static_cast<float>(*measurement_scale);
  options.match_predicted_boxes = association == "predicted";

  absl::StatusOr<std::unique_ptr<ByteTracker>> tracker = ByteTracker::Create(options);
  if (!tracker.ok()) return Fail(std::string(tracker.status().message()));
  absl::StatusOr<std::map<int64_t, std::vector<Detection>>> detections = ReadMotDetections(det_path);
  if (!detections.ok()) return Fail(std::string(detections.status().message()));
  if (detections->empty()) return Fail(det_path + " holds no detections");

  std::ofstream out(out_path, std::ios::trunc);
  if (!out) return Fail("cannot write " + out_path);

  const int64_t last_frame = detections->rbegin()->first;
  const std::vector<Detection> no_detections;
  std::set<int64_t> track_ids;
  int64_t rows = 0;
  int64_t detection_count = 0;
  double tracker_seconds = 0.0;
  for (int64_t frame = 1; frame <= last_frame; ++frame) {
    const auto it = detections->find(frame);
    const std::vector<Detection>& frame_detections = it == detections->end() ? no_detections : it->second;
    detection_count += static_cast<int64_t>(frame_detections.size());
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<std::vector<Track>> tracks = (*tracker)->Update(frame_detections);
    tracker_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!tracks.ok()) return Fail("frame " + std::to_string(frame) + ": " + std::string(tracks.status().message()));
    for (const Track& track : *tracks) {
      out << FormatMotResultRow(frame, track);
      track_ids.insert(track.id);
      ++rows;
    }
  }
  out.close();
  if (!out) return Fail("failed writing " + out_path);

  const double ms_per_frame = 1000.0 * tracker_seconds / static_cast<double>(last_frame);
  std::cerr << "track: " << last_frame << " frames, " << detection_count << " detections, " << track_ids.size()
            << " tracks, " << rows << " rows -> " << out_path << ", " << ms_per_frame << " ms/frame\n";
  if (json) {
    nlohmann::json result = {
        {"frames", last_frame},
        {"tracks", track_ids.size()},
        {"rows", rows},
        {"detections", detection_count},
        {"ms_per_frame", ms_per_frame},
        {"out", out_path},
        {"params",
         {{"track_thresh", *track_thresh},
          {"high_thresh", *high_thresh},
          {"match_thresh", *match_thresh},
          {"track_buffer", options.track_buffer},
          {"frame_rate", options.frame_rate},
          {"association", association},
          {"process_noise_scale", *process_scale},
          {"measurement_noise_scale", *measurement_scale}}},
    };
    std::cout << result.dump() << std::endl;
  } else {
    std::cout << "frames " << last_frame << "\ntracks " << track_ids.size() << "\nms_per_frame " << ms_per_frame
              << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace rackscan::tracking

RACKSCAN_EVAL_SUBCOMMAND("track", "ByteTrack over MOTChallenge detections -> MOTChallenge results",
                         rackscan::tracking::RunTrackEval);
