// `rackscan-eval detect`: scores a box detector against labelled images (see ../shared/docs/EVAL.md).
//
//   rackscan-eval detect --detector yolo:CFG:WEIGHTS --image PNG --kitti-label TXT [--json]
//       [--label-types Car,Van] [--keep-classes 2,7] [--conf 0.25] [--nms 0.45] [--iou 0.5]
//       [--input-width W --input-height H] [--resize auto|letterbox|stretch] [--agnostic-nms] [--repeat 10]
//
// Precision and recall at IoU >= --iou between the detections (of the kept classes) and the labelled
// objects of --label-types; detections on KITTI DontCare regions count as neither. ms_per_frame is the mean
// wall time of Detect() (letterbox, forward pass, decode, NMS) over --repeat calls after one warm-up call.
//
//   rackscan-eval detect --detector builtin[:WEIGHTS.rsbd] --seed S --frames N [--json] [--warehouse small|medium|large]
//       [--agvs 2] [--conf 0.35] [--nms 0.5] [--iou 0.5] [--min-visible 0.3] [--draw-dir DIR]
//
// The builtin backend is scored on N fresh simulator frames of seed S (use seeds 1..999: training uses >= 1000),
// rendered as the trainer renders them (builtin/sim_frames.h). Ground truth: the rendered boxes with
// visible_fraction >= --min-visible; detections on less visible boxes are ignored (neither TP nor FP).
// ms_per_frame is the mean wall time of Detect() on one libtorch thread over the N frames (after one warm-up).
// --draw-dir writes every frame as DIR/frame_NNNN.png with the ground truth in green, the ignored (barely
// visible) boxes in grey and the detections in red, for looking at what the detector misses.
//
//   rackscan-eval detect --detector oracle[:miss=..,fp=..,jitter=..,conf=..,conf_sd=..,min_visible=..,seed=..]
//       --seed S --frames N [--json] [the same simulator flags]
//
// The evaluation-only oracle (oracle_detector.h) is scored on the same frames as builtin, from their
// ground truth, so the figures check that its configured quality is the quality it has (e.g. recall near
// 1 - miss, precision falling with fp); ms_per_frame is then the oracle's own time, not a detector's.

#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "services/simulator/world.h"
#include "services/inventory_mapping/detection/box_matching.h"
#include "services/inventory_mapping/detection/builtin/sim_frames.h"
#include "services/inventory_mapping/detection/detector.h"
#include "services/inventory_mapping/detection/kitti_label.h"
#include "services/inventory_mapping/detection/oracle_detector.h"
#include "tests/eval/eval_json.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::detection {
namespace {

// Precision and recall of the run, null over nothing (MatchResult's own give 1 there, which reads as a score).
nlohmann::json Precision(const MatchResult& m) {
  return eval::Ratio(m.true_positives, m.true_positives + m.false_positives);
}
nlohmann::json Recall(const MatchResult& m) {
  return eval::Ratio(m.true_positives, m.true_positives + m.false_negatives);
}

constexpr int kExitOk = 0;
constexpr int kExitError = 1;
constexpr double kDefaultIouThreshold = 0.5;
constexpr int kDefaultRepeat = 10;
// COCO car and truck: KITTI's Car and Van labels.
constexpr char kDefaultKeepClasses[] = "2,7";
constexpr char kDefaultLabelTypes[] = "Car,Van";
constexpr char kDontCareType[] = "DontCare";

int Fail(const std::string& message) {
  std::cerr << "rackscan-eval detect: " << message << "\n";
  return kExitError;
}

bool ParseIntList(const std::string& text, std::vector<int>* values) {
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipWhitespace())) {
    int value = 0;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(part), &value)) return false;
    values->push_back(value);
  }
  return true;
}

// The yolo backend scored on one labelled image (--image, --kitti-label).
int RunYoloOnLabelledImage(const eval::EvalArgs& args, const std::string& spec) {
  absl::StatusOr<DetectorOptions> options = ParseDetectorSpec(spec);
  if (!options.ok()) return Fail(std::string(options.status().message()));

  const std::string image_path = args.GetString("image", "");
  const std::string label_path = args.GetString("kitti-label", "");
  const std::string label_types_text = args.GetString("label-types", kDefaultLabelTypes);
  const std::string keep_classes_text = args.GetString("keep-classes", kDefaultKeepClasses);
  const std::string resize_text = args.GetString("resize", "auto");
  const bool agnostic_nms = args.GetBool("agnostic-nms");
  const absl::StatusOr<double> confidence = args.GetDouble("conf", options->yolo.confidence_threshold);
  const absl::StatusOr<double> nms = args.GetDouble("nms", options->yolo.nms_iou_threshold);
  const absl::StatusOr<double> iou_threshold = args.GetDouble("iou", kDefaultIouThreshold);
  const absl::StatusOr<int64_t> input_width = args.GetInt("input-width", 0);
  const absl::StatusOr<int64_t> input_height = args.GetInt("input-height", 0);
  const absl::StatusOr<int64_t> repeat = args.GetInt("repeat", kDefaultRepeat);
  const bool json = args.GetBool("json");
  if (absl::Status status = args.Finish(); !status.ok()) return Fail(std::string(status.message()));
  for (const absl::Status& status : {confidence.status(), nms.status(), iou_threshold.status(), input_width.status(),
                                     input_height.status(), repeat.status()}) {
    if (!status.ok()) return Fail(std::string(status.message()));
  }
  if (image_path.empty() || label_path.empty()) {
    return Fail("the yolo backend is scored on a labelled image: give --image PNG and --kitti-label TXT");
  }
  if (*repeat < 1) return Fail("--repeat must be >= 1");
  if (!(*iou_threshold > 0.0 && *iou_threshold <= 1.0)) return Fail("--iou must be in (0, 1]");
  if (resize_text == "auto") {
    options->yolo.resize_mode = ResizeMode::kAuto;
  } else if (resize_text == "letterbox") {
    options->yolo.resize_mode = ResizeMode::kLetterbox;
  } else if (resize_text == "stretch") {
    options->yolo.resize_mode = ResizeMode::kStretch;
  } else {
    return Fail("--resize must be auto, letterbox or stretch");
  }
  options->yolo.class_agnostic_nms = agnostic_nms;
  options->yolo.confidence_threshold = static_cast<float>(*confidence);
  options->yolo.nms_iou_threshold = static_cast<float>(*nms);
  options->yolo.input_width_px = static_cast<int>(*input_width);
  options->yolo.input_height_px = static_cast<int>(*input_height);
  if (!ParseIntList(keep_classes_text, &options->yolo.class_ids_to_keep)) {
    return Fail("--keep-classes must be a comma-separated list of class ids, e.g. 2,7");
  }
  const std::vector<std::string> label_types = absl::StrSplit(label_types_text, ',', absl::SkipWhitespace());

  const cv::Mat image = cv::imread(image_path, cv::IMREAD_COLOR);
  if (image.empty()) return Fail("cannot read image '" + image_path + "'");
  absl::StatusOr<std::vector<KittiObject>> labels = ReadKittiLabels(label_path);
  if (!labels.ok()) return Fail(std::string(labels.status().message()));
  std::vector<Detection> truth;
  std::vector<Detection> ignore_regions;
  for (const KittiObject& object : *labels) {
    if (object.type == kDontCareType) {
      ignore_regions.push_back(object.box);
    } else if (std::find(label_types.begin(), label_types.end(), object.type) != label_types.end()) {
      truth.push_back(object.box);
    }
  }
  if (truth.empty()) return Fail("the label file holds no object of the types " + label_types_text);

  absl::StatusOr<std::unique_ptr<BoxDetector>> detector = CreateDetector(*options);
  if (!detector.ok()) return Fail(std::string(detector.status().message()));
  std::cerr << "detector " << (*detector)->Name() << ", image " << image.cols << "x" << image.rows << ", "
            << truth.size() << " labelled objects\n";

  absl::StatusOr<std::vector<Detection>> detections = (*detector)->Detect(image);  // warm-up, and the result
  if (!detections.ok()) return Fail(std::string(detections.status().message()));
  const auto start = std::chrono::steady_clock::now();
  for (int64_t i = 0; i < *repeat; ++i) {
    absl::StatusOr<std::vector<Detection>> again = (*detector)->Detect(image);
    if (!again.ok()) return Fail(std::string(again.status().message()));
  }
  const double ms_per_frame =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / *repeat;

  const MatchResult match = MatchDetections(*detections, truth, ignore_regions, *iou_threshold);
  nlohmann::json detections_json = nlohmann::json::array();
  for (size_t i = 0; i < detections->size(); ++i) {
    const Detection& d = (*detections)[i];
    detections_json.push_back({{"x_min", d.x_min},
                               {"y_min", d.y_min},
                               {"x_max", d.x_max},
                               {"y_max", d.y_max},
                               {"confidence", d.confidence},
                               {"class_id", d.class_id},
                               {"matched_label", match.matched_truth[i]}});
  }
  const nlohmann::json result = {{"detector", (*detector)->Name()},
                                 {"image", image_path},
                                 {"labels", truth.size()},
                                 {"ignore_regions", ignore_regions.size()},
                                 {"iou_threshold", *iou_threshold},
                                 {"confidence_threshold", options->yolo.confidence_threshold},
                                 {"precision", Precision(match)},
                                 {"recall", Recall(match)},
                                 {"true_positives", match.true_positives},
                                 {"false_positives", match.false_positives},
                                 {"false_negatives", match.false_negatives},
                                 {"ignored_detections", match.ignored},
                                 {"ms_per_frame", ms_per_frame},
                                 {"frames_timed", *repeat},
                                 {"detections", detections_json}};
  if (json) {
    std::cout << result.dump() << "\n";
  } else {
    std::cout << "detector " << (*detector)->Name() << "\nprecision " << Precision(match).dump() << " recall "
              << Recall(match).dump() << " (TP " << match.true_positives << ", FP " << match.false_positives << ", FN "
              << match.false_negatives << ", ignored " << match.ignored << ") at IoU " << *iou_threshold
              << "\nms_per_frame " << ms_per_frame << "\n";
  }
  return kExitOk;
}

// `frame` with its truth (green), ignored boxes (grey) and `detections` (red) drawn on it.
cv::Mat DrawBoxes(const builtin::LabelledFrame& frame, const std::vector<Detection>& detections) {
  cv::Mat canvas = frame.bgr.clone();
  const auto draw = [&canvas](const Detection& box, const cv::Scalar& colour) {
    cv::rectangle(canvas, cv::Point(static_cast<int>(box.x_min), static_cast<int>(box.y_min)),
                  cv::Point(static_cast<int>(box.x_max), static_cast<int>(box.y_max)), colour, 1);
  };
  for (const Detection& box : frame.ignore) draw(box, cv::Scalar(128, 128, 128));
  for (const Detection& box : frame.truth) draw(box, cv::Scalar(0, 255, 0));
  for (const Detection& box : detections) draw(box, cv::Scalar(0, 0, 255));
  return canvas;
}

// The builtin or the oracle backend scored on fresh simulator frames (--seed, --frames).
int RunOnSimulatorFrames(const eval::EvalArgs& args, const std::string& spec) {
  const bool oracle_backend = spec.substr(0, spec.find(':')) == "oracle";
  absl::StatusOr<OracleOptions> oracle_options = OracleOptions();
  if (oracle_backend) oracle_options = ParseOracleSpec(spec);
  if (!oracle_options.ok()) return Fail(std::string(oracle_options.status().message()));
  absl::StatusOr<DetectorOptions> options = oracle_backend ? DetectorOptions() : ParseDetectorSpec(spec);
  if (!options.ok()) return Fail(std::string(options.status().message()));
  const absl::StatusOr<int64_t> seed = args.GetInt("seed", -1);
  const absl::StatusOr<int64_t> frames = args.GetInt("frames", 0);
  const absl::StatusOr<int64_t> agvs = args.GetInt("agvs", builtin::SimFrameOptions().num_agvs);
  const std::string warehouse_text = args.GetString("warehouse", "medium");
  if (oracle_backend && (args.Has("conf") || args.Has("nms"))) {
    return Fail("--conf and --nms are the builtin net's thresholds; the oracle has none (see its options)");
  }
  const absl::StatusOr<double> confidence = args.GetDouble("conf", options->builtin.confidence_threshold);
  const absl::StatusOr<double> nms = args.GetDouble("nms", options->builtin.nms_iou_threshold);
  const absl::StatusOr<double> iou_threshold = args.GetDouble("iou", kDefaultIouThreshold);
  const absl::StatusOr<double> min_visible = args.GetDouble("min-visible", builtin::kDefaultMinVisibleFraction);
  const std::string draw_dir = args.GetString("draw-dir", "");
  const bool json = args.GetBool("json");
  if (absl::Status status = args.Finish(); !status.ok()) return Fail(std::string(status.message()));
  for (const absl::Status& status : {seed.status(), frames.status(), agvs.status(), confidence.status(), nms.status(),
                                     iou_threshold.status(), min_visible.status()}) {
    if (!status.ok()) return Fail(std::string(status.message()));
  }
  if (*seed < 1) {
    return Fail(absl::StrCat("the ", oracle_backend ? "oracle" : "builtin",
                             " backend is scored on simulator frames: give --seed S (1..999) and --frames N"));
  }
  if (*frames < 1) return Fail("--frames must be >= 1");
  if (!(*iou_threshold > 0.0 && *iou_threshold <= 1.0)) return Fail("--iou must be in (0, 1]");
  absl::StatusOr<sim::WarehousePreset> preset = sim::ParseWarehousePreset(warehouse_text);
  if (!preset.ok()) return Fail(std::string(preset.status().message()));
  if (*seed >= 1000) std::cerr << "warning: seeds >= 1000 are training seeds; the score is not on fresh data\n";
  options->builtin.confidence_threshold = static_cast<float>(*confidence);
  options->builtin.nms_iou_threshold = static_cast<float>(*nms);
  options->builtin.num_threads = 1;

  builtin::SimFrameOptions frame_options;
  frame_options.seed = static_cast<uint64_t>(*seed);
  frame_options.warehouse = *preset;
  frame_options.num_agvs = static_cast<int>(*agvs);
  frame_options.min_visible_fraction = *min_visible;
  absl::StatusOr<std::vector<builtin::LabelledFrame>> labelled =
      builtin::RenderLabelledFrames(frame_options, static_cast<int>(*frames));
  if (!labelled.ok()) return Fail(std::string(labelled.status().message()));

  // One frame's detections: the builtin net on the image, or the oracle on the frame's ground truth.
  std::function<absl::StatusOr<std::vector<Detection>>(const builtin::LabelledFrame&)> detect;
  std::string detector_name;
  std::unique_ptr<BoxDetector> box_detector;
  std::optional<OracleDetector> oracle;
  if (oracle_backend) {
    oracle.emplace(*oracle_options);
    detector_name = absl::StrFormat("oracle(miss=%g,fp=%g,jitter=%g,conf=%g,conf_sd=%g,min_visible=%g,seed=%d)",
                                    oracle_options->miss_rate, oracle_options->false_positives_per_frame,
                                    oracle_options->jitter_px, oracle_options->confidence_mean,
                                    oracle_options->confidence_stddev, oracle_options->min_visible_fraction,
                                    oracle_options->seed);
    detect = [&oracle](const builtin::LabelledFrame& frame) -> absl::StatusOr<std::vector<Detection>> {
      std::vector<TruthBox> truth;
      for (size_t i = 0; i < frame.truth.size(); ++i) truth.push_back({frame.truth[i], frame.truth_visible_fraction[i]});
      for (size_t i = 0; i < frame.ignore.size(); ++i) {
        truth.push_back({frame.ignore[i], frame.ignore_visible_fraction[i]});
      }
      return oracle->Detect(truth, frame.bgr.cols, frame.bgr.rows);
    };
  } else {
    absl::StatusOr<std::unique_ptr<BoxDetector>> created = CreateDetector(*options);
    if (!created.ok()) return Fail(std::string(created.status().message()));
    box_detector = std::move(*created);
    detector_name = box_detector->Name();
    detect = [&box_detector](const builtin::LabelledFrame& frame) { return box_detector->Detect(frame.bgr); };
    // A warm-up call, so that the timing below leaves out one-off initialisation.
    if (absl::StatusOr<std::vector<Detection>> warm = detect(labelled->front()); !warm.ok()) {
      return Fail(std::string(warm.status().message()));
    }
  }
  std::cerr << "detector " << detector_name << ", " << labelled->size() << " frames of seed " << *seed << " ("
            << warehouse_text << ")\n";
  if (!draw_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(draw_dir, error);
    if (error) return Fail("cannot create --draw-dir " + draw_dir + ": " + error.message());
  }
  MatchResult total;
  int64_t truth_boxes = 0;
  double detect_ms = 0.0;
  int frame_index = 0;
  for (const builtin::LabelledFrame& frame : *labelled) {
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<std::vector<Detection>> detections = detect(frame);
    detect_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!detections.ok()) return Fail(std::string(detections.status().message()));
    const MatchResult match = MatchDetections(*detections, frame.truth, frame.ignore, *iou_threshold);
    total.true_positives += match.true_positives;
    total.false_positives += match.false_positives;
    total.false_negatives += match.false_negatives;
    total.ignored += match.ignored;
    truth_boxes += static_cast<int64_t>(frame.truth.size());
    if (!draw_dir.empty()) {
      const std::string path = absl::StrFormat("%s/frame_%04d.png", draw_dir, frame_index);
      if (!cv::imwrite(path, DrawBoxes(frame, *detections))) return Fail("cannot write " + path);
    }
    ++frame_index;
  }
  const double ms_per_frame = detect_ms / static_cast<double>(labelled->size());
  nlohmann::json result = {{"detector", detector_name},
                                 {"seed", *seed},
                                 {"warehouse", warehouse_text},
                                 {"frames", labelled->size()},
                                 {"truth_boxes", truth_boxes},
                                 {"min_visible_fraction", *min_visible},
                                 {"iou_threshold", *iou_threshold},
                                 {"confidence_threshold", options->builtin.confidence_threshold},
                                 {"precision", Precision(total)},
                                 {"recall", Recall(total)},
                                 {"true_positives", total.true_positives},
                                 {"false_positives", total.false_positives},
                                 {"false_negatives", total.false_negatives},
                                 {"ignored_detections", total.ignored},
                                 {"ms_per_frame", ms_per_frame},
                                 {"threads", options->builtin.num_threads}};
  if (oracle_backend) {
    result.erase("confidence_threshold");
    result.erase("threads");
  }
  if (json) {
    std::cout << result.dump() << "\n";
  } else {
    std::cout << "detector " << detector_name << "\nprecision " << Precision(total).dump() << " recall "
              << Recall(total).dump() << " (TP " << total.true_positives << ", FP " << total.false_positives << ", FN "
              << total.false_negatives << ", ignored " << total.ignored << ") at IoU " << *iou_threshold << " over "
              << labelled->size() << " frames\nms_per_frame " << ms_per_frame << "\n";
  }
  return kExitOk;
}

// Dispatches on the backend named by --detector: builtin and oracle on simulator frames, yolo on a labelled
// image.
int RunDetectEval(const eval::EvalArgs& args) {
  const std::string spec = args.GetString("detector", "");
  if (spec.empty()) {
    return Fail("--detector is required: yolo:CFG:WEIGHTS, yolo:MODEL.onnx, builtin[:WEIGHTS] or oracle[:OPTIONS]");
  }
  const std::string backend = spec.substr(0, spec.find(':'));
  if (backend == "builtin" || backend == "oracle") return RunOnSimulatorFrames(args, spec);
  return RunYoloOnLabelledImage(args, spec);
}

}  // namespace
}  // namespace rackscan::detection

RACKSCAN_EVAL_SUBCOMMAND("detect",
                         "score a box detector: --detector yolo:CFG:WEIGHTS --image PNG --kitti-label TXT, or "
                         "--detector builtin|oracle --seed S --frames N",
                         rackscan::detection::RunDetectEval);
