#include "services/inventory_mapping/detection/yolo_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"

namespace rackscan::detection {
namespace {

// Pixel values 0..255 become 0..1 at the network input, as in every YOLO exporter.
constexpr double kPixelToUnitScale = 1.0 / 255.0;
// The YOLOv7 / YOLOv5 P5 anchors, (w, h) in network-input pixels, for strides 8, 16 and 32.
const std::vector<std::vector<float>>& DefaultAnchorsPx() {
  static const auto* const kAnchors = new std::vector<std::vector<float>>{
      {12, 16, 19, 36, 40, 28}, {36, 75, 76, 55, 72, 146}, {142, 110, 192, 243, 459, 401}};
  return *kAnchors;
}
// Values per row ahead of the class scores: (cx, cy, w, h, objectness) and, for YOLOv8, (cx, cy, w, h).
constexpr int kBoxAndObjectnessValues = 5;
constexpr int kBoxValues = 4;

// One candidate box in network-input pixels, before NMS.
struct Candidate {
  float center_x_px;
  float center_y_px;
  float width_px;
  float height_px;
  float confidence;
  int class_id;
};

std::string ShapeString(const cv::Mat& mat) {
  std::vector<int> dims;
  for (int i = 0; i < mat.dims; ++i) dims.push_back(mat.size[i]);
  return absl::StrCat("[", absl::StrJoin(dims, ", "), "]");
}

std::string ShapesString(const std::vector<cv::Mat>& mats) {
  std::vector<std::string> shapes;
  for (const cv::Mat& mat : mats) shapes.push_back(ShapeString(mat));
  return absl::StrJoin(shapes, ", ");
}

float Sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

// Which class ids may be reported: all of them when the filter is empty.
class ClassFilter {
 public:
  ClassFilter(const std::vector<int>& keep, int num_classes) : keep_all_(keep.empty()), keep_(num_classes, false) {
    for (int id : keep) {
      if (id >= 0 && id < num_classes) keep_[id] = true;
    }
  }
  bool Keeps(int class_id) const { return keep_all_ || keep_[class_id]; }

 private:
  bool keep_all_;
  std::vector<bool> keep_;
};

// The best kept class among `num_classes` scores spaced `step` floats apart. Returns -1 if no class is kept.
int BestClass(const float* scores, int num_classes, int step, const ClassFilter& filter, float* best_score) {
  int best = -1;
  *best_score = 0.0f;
  for (int c = 0; c < num_classes; ++c) {
    const float score = scores[static_cast<size_t>(c) * step];
    if (filter.Keeps(c) && (best < 0 || score > *best_score)) {
      best = c;
      *best_score = score;
    }
  }
  return best;
}

// Checks the class count read from an output against options.num_classes and options.class_ids_to_keep.
absl::Status CheckNumClasses(int inferred, const YoloDetectorOptions& options, const cv::Mat& output,
                             YoloOutputLayout layout) {
  const int configured = options.num_classes;
  if (inferred < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("output ", ShapeString(output), " has no class scores for layout ", YoloOutputLayoutName(layout)));
  }
  if (configured > 0 && configured != inferred) {
    return absl::InvalidArgumentError(absl::StrCat("output ", ShapeString(output), " holds ", inferred,
                                                   " classes for layout ", YoloOutputLayoutName(layout),
                                                   " but num_classes is ", configured));
  }
  for (int id : options.class_ids_to_keep) {
    if (id >= inferred) {
      return absl::InvalidArgumentError(absl::StrCat("class_ids_to_keep holds class ", id, " but output ",
                                                     ShapeString(output), " has ", inferred, " classes (0..",
                                                     inferred - 1, ")"));
    }
  }
  return absl::OkStatus();
}

// [1, N, 5 + nc] (or [N, 5 + nc]) rows in network-input pixels; confidence = objectness * class score.
absl::Status DecodeRowsWithObjectness(const cv::Mat& output, const YoloDetectorOptions& options,
                                      std::vector<Candidate>* candidates) {
  const bool batched = output.dims == 3 && output.size[0] == 1;
  if (!batched && output.dims != 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("layout rows_with_objectness expects an output [1, N, 5 + nc], got ", ShapeString(output)));
  }
  const int rows = batched ? output.size[1] : output.size[0];
  const int values = batched ? output.size[2] : output.size[1];
  const int num_classes = values - kBoxAndObjectnessValues;
  if (absl::Status status = CheckNumClasses(num_classes, options, output, YoloOutputLayout::kRowsWithObjectness);
      !status.ok()) {
    return status;
  }
  const ClassFilter filter(options.class_ids_to_keep, num_classes);
  const float* data = output.ptr<float>();
  for (int r = 0; r < rows; ++r) {
    const float* row = data + static_cast<size_t>(r) * values;
    const float objectness = row[4];
    if (objectness < options.confidence_threshold) continue;  // confidence <= objectness
    float best_score = 0.0f;
    const int best = BestClass(row + kBoxAndObjectnessValues, num_classes, 1, filter, &best_score);
    const float confidence = objectness * best_score;
    if (best < 0 || confidence < options.confidence_threshold) continue;
    candidates->push_back({row[0], row[1], row[2], row[3], confidence, best});
  }
  return absl::OkStatus();
}

// [1, 4 + nc, N]: column n holds (cx, cy, w, h, class scores) in network-input pixels; no objectness.
absl::Status DecodeYoloV8(const cv::Mat& output, const YoloDetectorOptions& options,
                          std::vector<Candidate>* candidates) {
  if (output.dims != 3 || output.size[0] != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("layout yolov8 expects an output [1, 4 + nc, N], got ", ShapeString(output)));
  }
  const int values = output.size[1];
  const int columns = output.size[2];
  const int num_classes = values - kBoxValues;
  if (absl::Status status = CheckNumClasses(num_classes, options, output, YoloOutputLayout::kYoloV8); !status.ok()) {
    return status;
  }
  const ClassFilter filter(options.class_ids_to_keep, num_classes);
  const float* data = output.ptr<float>();
  for (int n = 0; n < columns; ++n) {
    float best_score = 0.0f;
    const int best =
        BestClass(data + static_cast<size_t>(kBoxValues) * columns + n, num_classes, columns, filter, &best_score);
    if (best < 0 || best_score < options.confidence_threshold) continue;
    candidates->push_back({data[n], data[static_cast<size_t>(columns) + n], data[2 * static_cast<size_t>(columns) + n],
                           data[3 * static_cast<size_t>(columns) + n], best_score, best});
  }
  return absl::OkStatus();
}

// Raw heads [1, na, H, W, 5 + nc] of logits; the grid decode of YOLOv5/v7 (see YoloOutputLayout::kYoloV7Raw).
absl::Status DecodeYoloV7Raw(const std::vector<cv::Mat>& outputs, const YoloDetectorOptions& options,
                             int input_width_px, int input_height_px, std::vector<Candidate>* candidates) {
  constexpr int kHeadDims = 5;
  std::vector<const cv::Mat*> heads;
  for (const cv::Mat& output : outputs) {
    if (output.dims != kHeadDims || output.size[0] != 1) {
      return absl::InvalidArgumentError(absl::StrCat(
          "layout yolov7_raw expects every output to be a head [1, na, H, W, 5 + nc], got ", ShapesString(outputs)));
    }
    heads.push_back(&output);
  }
  // The finest grid has the smallest stride, which takes the first anchor group.
  std::sort(heads.begin(), heads.end(), [](const cv::Mat* a, const cv::Mat* b) { return a->size[2] > b->size[2]; });
  const std::vector<std::vector<float>>& anchors = options.anchors_px.empty() ? DefaultAnchorsPx() : options.anchors_px;
  if (anchors.size() != heads.size()) {
    return absl::InvalidArgumentError(absl::StrCat("layout yolov7_raw: the model has ", heads.size(),
                                                   " heads but there are ", anchors.size(),
                                                   " anchor groups; set anchors_px to the model's anchors"));
  }
  for (size_t h = 0; h < heads.size(); ++h) {
    const cv::Mat& head = *heads[h];
    const int num_anchors = head.size[1];
    const int grid_height = head.size[2];
    const int grid_width = head.size[3];
    const int values = head.size[4];
    const int num_classes = values - kBoxAndObjectnessValues;
    if (absl::Status status = CheckNumClasses(num_classes, options, head, YoloOutputLayout::kYoloV7Raw); !status.ok()) {
      return status;
    }
    if (static_cast<int>(anchors[h].size()) != 2 * num_anchors) {
      return absl::InvalidArgumentError(absl::StrCat("layout yolov7_raw: head ", ShapeString(head), " has ",
                                                     num_anchors, " anchors but anchor group ", h, " holds ",
                                                     anchors[h].size() / 2, " (w, h) pairs"));
    }
    if (input_width_px % grid_width != 0 || input_height_px % grid_height != 0 ||
        input_width_px / grid_width != input_height_px / grid_height) {
      return absl::InvalidArgumentError(absl::StrCat("layout yolov7_raw: head ", ShapeString(head),
                                                     " is not a whole-stride grid of the ", input_width_px, "x",
                                                     input_height_px, " input"));
    }
    const float stride_px = static_cast<float>(input_width_px / grid_width);
    const ClassFilter filter(options.class_ids_to_keep, num_classes);
    const float* data = head.ptr<float>();
    for (int a = 0; a < num_anchors; ++a) {
      for (int gy = 0; gy < grid_height; ++gy) {
        for (int gx = 0; gx < grid_width; ++gx) {
          const float* cell = data + ((static_cast<size_t>(a) * grid_height + gy) * grid_width + gx) * values;
          const float objectness = Sigmoid(cell[4]);
          if (objectness < options.confidence_threshold) continue;
          float best_logit = 0.0f;
          const int best = BestClass(cell + kBoxAndObjectnessValues, num_classes, 1, filter, &best_logit);
          const float confidence = objectness * Sigmoid(best_logit);  // the sigmoid keeps the order
          if (best < 0 || confidence < options.confidence_threshold) continue;
          const float sx = Sigmoid(cell[0]);
          const float sy = Sigmoid(cell[1]);
          const float sw = 2.0f * Sigmoid(cell[2]);
          const float sh = 2.0f * Sigmoid(cell[3]);
          candidates->push_back({(2.0f * sx - 0.5f + gx) * stride_px, (2.0f * sy - 0.5f + gy) * stride_px,
                                 sw * sw * anchors[h][2 * a], sh * sh * anchors[h][2 * a + 1], confidence, best});
        }
      }
    }
  }
  return absl::OkStatus();
}

// One [N, 5 + nc] output per Darknet [yolo] layer, boxes normalized to the input, scores already
// multiplied by the objectness.
absl::Status DecodeDarknet(const std::vector<cv::Mat>& outputs, const YoloDetectorOptions& options, int input_width_px,
                           int input_height_px, std::vector<Candidate>* candidates) {
  for (const cv::Mat& output : outputs) {
    if (output.dims != 2) {
      return absl::InvalidArgumentError(
          absl::StrCat("layout darknet expects outputs [N, 5 + nc], got ", ShapesString(outputs)));
    }
    const int rows = output.size[0];
    const int values = output.size[1];
    const int num_classes = values - kBoxAndObjectnessValues;
    if (absl::Status status = CheckNumClasses(num_classes, options, output, YoloOutputLayout::kDarknet); !status.ok()) {
      return status;
    }
    const ClassFilter filter(options.class_ids_to_keep, num_classes);
    for (int r = 0; r < rows; ++r) {
      const float* row = output.ptr<float>(r);
      float best_score = 0.0f;
      const int best = BestClass(row + kBoxAndObjectnessValues, num_classes, 1, filter, &best_score);
      if (best < 0 || best_score < options.confidence_threshold) continue;
      candidates->push_back({row[0] * input_width_px, row[1] * input_height_px, row[2] * input_width_px,
                             row[3] * input_height_px, best_score, best});
    }
  }
  return absl::OkStatus();
}

// The 3-D output an auto-detected single-tensor layout decodes (see YoloOutputLayout::kAuto), or nullptr.
const cv::Mat* FirstThreeDimensionalOutput(const std::vector<cv::Mat>& outputs) {
  for (const cv::Mat& output : outputs) {
    if (output.dims == 3 && output.size[0] == 1) return &output;
  }
  return nullptr;
}

absl::StatusOr<YoloOutputLayout> DetectLayout(const std::vector<cv::Mat>& outputs, const YoloDetectorOptions& options) {
  if (!options.config_path.empty()) return YoloOutputLayout::kDarknet;
  constexpr int kHeadDims = 5;
  if (!outputs.empty() &&
      std::all_of(outputs.begin(), outputs.end(), [](const cv::Mat& m) { return m.dims == kHeadDims; })) {
    return YoloOutputLayout::kYoloV7Raw;
  }
  const cv::Mat* output = FirstThreeDimensionalOutput(outputs);
  if (output != nullptr) {
    const int a = output->size[1];
    const int b = output->size[2];
    if (options.num_classes > 0) {
      if (b == kBoxAndObjectnessValues + options.num_classes) return YoloOutputLayout::kRowsWithObjectness;
      if (a == kBoxValues + options.num_classes) return YoloOutputLayout::kYoloV8;
    } else if (a != b) {
      return a > b ? YoloOutputLayout::kRowsWithObjectness : YoloOutputLayout::kYoloV8;
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("cannot tell the YOLO output layout from the output shapes ", ShapesString(outputs),
                   (options.num_classes > 0 ? absl::StrCat(" with num_classes ", options.num_classes) : std::string()),
                   "; set the layout explicitly"));
}

absl::Status DecodeOutputs(const std::vector<cv::Mat>& outputs, YoloOutputLayout layout,
                           const YoloDetectorOptions& options, int input_width_px, int input_height_px,
                           std::vector<Candidate>* candidates) {
  for (const cv::Mat& output : outputs) {
    if (output.type() != CV_32F || !output.isContinuous()) {
      return absl::InvalidArgumentError(
          absl::StrCat("expected continuous float32 outputs, got type ", output.type(), " ", ShapeString(output)));
    }
  }
  switch (layout) {
    case YoloOutputLayout::kRowsWithObjectness: {
      const cv::Mat* output = FirstThreeDimensionalOutput(outputs);
      if (output == nullptr && outputs.size() == 1) output = &outputs[0];
      if (output == nullptr) {
        return absl::InvalidArgumentError(
            absl::StrCat("layout rows_with_objectness expects an output [1, N, 5 + nc], got ", ShapesString(outputs)));
      }
      return DecodeRowsWithObjectness(*output, options, candidates);
    }
    case YoloOutputLayout::kYoloV8: {
      const cv::Mat* output = FirstThreeDimensionalOutput(outputs);
      if (output == nullptr) {
        return absl::InvalidArgumentError(
            absl::StrCat("layout yolov8 expects an output [1, 4 + nc, N], got ", ShapesString(outputs)));
      }
      return DecodeYoloV8(*output, options, candidates);
    }
    case YoloOutputLayout::kYoloV7Raw:
      return DecodeYoloV7Raw(outputs, options, input_width_px, input_height_px, candidates);
    case YoloOutputLayout::kDarknet:
      return DecodeDarknet(outputs, options, input_width_px, input_height_px, candidates);
    case YoloOutputLayout::kAuto:
      break;
  }
  return absl::InternalError("output layout not resolved");
}

// What a Darknet cfg's [net] section says about the input.
struct DarknetNetSection {
  int width_px = 0;
  int height_px = 0;
  bool letter_box = false;
};

// Reads width=, height= and letter_box= of the [net] section of a Darknet cfg. NOT_FOUND / INVALID_ARGUMENT
// when the file cannot be read or has no [net] size.
absl::StatusOr<DarknetNetSection> ReadDarknetNetSection(const std::string& cfg_path) {
  std::ifstream in(cfg_path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read Darknet cfg '", cfg_path, "'"));
  std::string line;
  bool in_net = false;
  int width = 0;
  int height = 0;
  int letter_box = 0;
  while (std::getline(in, line)) {
    const absl::string_view stripped = absl::StripAsciiWhitespace(line);
    if (stripped.empty() || stripped[0] == '#' || stripped[0] == ';') continue;
    if (stripped[0] == '[') {
      if (in_net) break;
      in_net = stripped == "[net]" || stripped == "[network]";
      continue;
    }
    if (!in_net) continue;
    const size_t equals = stripped.find('=');
    if (equals == absl::string_view::npos) continue;
    const absl::string_view key = absl::StripAsciiWhitespace(stripped.substr(0, equals));
    const absl::string_view value = absl::StripAsciiWhitespace(stripped.substr(equals + 1));
    if (key == "width" && !absl::SimpleAtoi(value, &width)) width = -1;
    if (key == "height" && !absl::SimpleAtoi(value, &height)) height = -1;
    if (key == "letter_box" && !absl::SimpleAtoi(value, &letter_box)) letter_box = 0;
  }
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("Darknet cfg '", cfg_path, "' has no positive width= and height= in its [net] section"));
  }
  return DarknetNetSection{width, height, letter_box == 1};
}

absl::Status ValidateOptions(const YoloDetectorOptions& options) {
  if (options.model_path.empty()) {
    return absl::InvalidArgumentError("yolo detector: model_path is empty (an .onnx file or Darknet .weights)");
  }
  if (!(options.confidence_threshold >= 0.0f && options.confidence_threshold <= 1.0f)) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: confidence_threshold must be in [0, 1], got ", options.confidence_threshold));
  }
  if (!(options.nms_iou_threshold >= 0.0f && options.nms_iou_threshold <= 1.0f)) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: nms_iou_threshold must be in [0, 1], got ", options.nms_iou_threshold));
  }
  if (options.input_width_px < 0 || options.input_height_px < 0) {
    return absl::InvalidArgumentError(absl::StrCat("yolo detector: input size must be >= 0 (0 = from the model), got ",
                                                   options.input_width_px, "x", options.input_height_px));
  }
  if ((options.input_width_px == 0) != (options.input_height_px == 0)) {
    return absl::InvalidArgumentError("yolo detector: set both input_width_px and input_height_px, or neither");
  }
  if (!(options.letterbox_pad_value >= 0.0 && options.letterbox_pad_value <= 255.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: letterbox_pad_value must be in [0, 255], got ", options.letterbox_pad_value));
  }
  if (options.max_detections <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: max_detections must be > 0, got ", options.max_detections));
  }
  if (options.num_classes < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: num_classes must be >= 0 (0 = from the output), got ", options.num_classes));
  }
  for (int id : options.class_ids_to_keep) {
    if (id < 0) {
      return absl::InvalidArgumentError(absl::StrCat("yolo detector: class_ids_to_keep holds a negative id ", id));
    }
  }
  for (const std::vector<float>& group : options.anchors_px) {
    if (group.empty() || group.size() % 2 != 0 ||
        std::any_of(group.begin(), group.end(), [](float v) { return !(v > 0.0f) || !std::isfinite(v); })) {
      return absl::InvalidArgumentError(
          "yolo detector: each anchors_px group must hold (w, h) pairs of positive, finite pixel sizes");
    }
  }
  return absl::OkStatus();
}

// OpenCV 4.6 loads a truncated Darknet weights file without complaint (the missing weights are left
// uninitialized), so the file size is checked against the parameters the cfg needs: the header
// (major, minor, revision as int32, then `seen` as int64 from format 0.2 on, else int32) followed by float32
// parameters, which OpenCV holds as the blobs of every layer but the [yolo] (Region) layers' anchors.
absl::Status CheckDarknetWeightsSize(const cv::dnn::Net& net, const std::string& weights_path) {
  constexpr int kHeaderInt32s = 3;
  constexpr int kSeenInt64FromVersion = 2;  // major * 10 + minor
  std::ifstream in(weights_path, std::ios::binary);
  int32_t version[kHeaderInt32s] = {0, 0, 0};
  if (!in.read(reinterpret_cast<char*>(version), sizeof(version))) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: Darknet weights '", weights_path, "' are too short to hold a header"));
  }
  const bool seen_is_int64 = version[0] * 10 + version[1] >= kSeenInt64FromVersion;
  const uint64_t header_bytes = sizeof(version) + (seen_is_int64 ? sizeof(int64_t) : sizeof(int32_t));
  std::error_code error;
  const uint64_t file_bytes = std::filesystem::file_size(weights_path, error);
  if (error) return absl::NotFoundError(absl::StrCat("yolo detector: cannot stat '", weights_path, "'"));
  uint64_t needed_floats = 0;
  for (const std::string& name : net.getLayerNames()) {
    const cv::Ptr<cv::dnn::Layer> layer = net.getLayer(name);
    if (layer->type == "Region") continue;
    for (const cv::Mat& blob : layer->blobs) needed_floats += blob.total();
  }
  const uint64_t needed_bytes = header_bytes + needed_floats * sizeof(float);
  if (file_bytes != needed_bytes) {
    return absl::InvalidArgumentError(absl::StrCat("yolo detector: Darknet weights '", weights_path, "' hold ",
                                                   file_bytes, " bytes but the cfg needs ", needed_bytes, " (",
                                                   needed_floats, " float32 parameters after a ", header_bytes,
                                                   "-byte header): the file is truncated or belongs to another cfg"));
  }
  return absl::OkStatus();
}

absl::Status CheckFileExists(const std::string& path, const std::string& what) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    return absl::NotFoundError(absl::StrCat("yolo detector: ", what, " '", path, "' does not exist or is not a file"));
  }
  return absl::OkStatus();
}

}  // namespace

std::string YoloOutputLayoutName(YoloOutputLayout layout) {
  switch (layout) {
    case YoloOutputLayout::kAuto:
      return "auto";
    case YoloOutputLayout::kRowsWithObjectness:
      return "rows_with_objectness";
    case YoloOutputLayout::kYoloV7Raw:
      return "yolov7_raw";
    case YoloOutputLayout::kYoloV8:
      return "yolov8";
    case YoloOutputLayout::kDarknet:
      return "darknet";
  }
  return "unknown";
}

LetterboxTransform ComputeLetterbox(int image_width_px, int image_height_px, int input_width_px, int input_height_px,
                                    bool letterbox) {
  LetterboxTransform transform;
  if (!letterbox) {
    transform.scale_x = static_cast<double>(input_width_px) / image_width_px;
    transform.scale_y = static_cast<double>(input_height_px) / image_height_px;
    transform.resized_width_px = input_width_px;
    transform.resized_height_px = input_height_px;
    return transform;
  }
  const double scale = std::min(static_cast<double>(input_width_px) / image_width_px,
                                static_cast<double>(input_height_px) / image_height_px);
  transform.resized_width_px = std::clamp(static_cast<int>(std::lround(image_width_px * scale)), 1, input_width_px);
  transform.resized_height_px = std::clamp(static_cast<int>(std::lround(image_height_px * scale)), 1, input_height_px);
  // The scale actually applied by the resize, per axis, so the mapping back is exact.
  transform.scale_x = static_cast<double>(transform.resized_width_px) / image_width_px;
  transform.scale_y = static_cast<double>(transform.resized_height_px) / image_height_px;
  transform.pad_x_px = (input_width_px - transform.resized_width_px) / 2;
  transform.pad_y_px = (input_height_px - transform.resized_height_px) / 2;
  return transform;
}

absl::StatusOr<std::unique_ptr<YoloDetector>> YoloDetector::Create(const YoloDetectorOptions& options) {
  if (absl::Status status = ValidateOptions(options); !status.ok()) return status;
  const bool darknet = !options.config_path.empty();
  if (absl::Status status = CheckFileExists(options.model_path, darknet ? "Darknet weights" : "model"); !status.ok()) {
    return status;
  }
  int input_width_px = options.input_width_px;
  int input_height_px = options.input_height_px;
  bool letterbox = options.resize_mode != ResizeMode::kStretch;
  if (darknet) {
    if (absl::Status status = CheckFileExists(options.config_path, "Darknet cfg"); !status.ok()) return status;
    absl::StatusOr<DarknetNetSection> net_section = ReadDarknetNetSection(options.config_path);
    if (!net_section.ok()) return net_section.status();
    if (input_width_px == 0) {
      input_width_px = net_section->width_px;
      input_height_px = net_section->height_px;
    }
    if (options.resize_mode == ResizeMode::kAuto) letterbox = net_section->letter_box;
  } else if (input_width_px == 0) {
    input_width_px = YoloDetectorOptions::kDefaultOnnxInputSizePx;
    input_height_px = YoloDetectorOptions::kDefaultOnnxInputSizePx;
  }
  if (darknet && options.layout != YoloOutputLayout::kAuto && options.layout != YoloOutputLayout::kDarknet) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: a Darknet model (config_path set) has layout darknet, not ",
                     YoloOutputLayoutName(options.layout)));
  }
  if (!darknet && options.layout == YoloOutputLayout::kDarknet) {
    return absl::InvalidArgumentError("yolo detector: layout darknet needs config_path (the Darknet .cfg)");
  }

  cv::dnn::Net net;
  try {
    net = darknet ? cv::dnn::readNetFromDarknet(options.config_path, options.model_path)
                  : cv::dnn::readNetFromONNX(options.model_path);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("yolo detector: OpenCV could not load ",
                                                   darknet ? "Darknet model '" : "ONNX model '", options.model_path,
                                                   "': ", e.what()));
  }
  if (net.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: OpenCV loaded an empty network from '", options.model_path, "'"));
  }
  if (darknet) {
    if (absl::Status status = CheckDarknetWeightsSize(net, options.model_path); !status.ok()) return status;
  }
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);

  std::unique_ptr<YoloDetector> detector(
      new YoloDetector(options, std::move(net), input_width_px, input_height_px, letterbox));
  try {
    detector->output_names_ = detector->net_.getUnconnectedOutLayersNames();
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: model '", options.model_path, "' has no usable outputs: ", e.what()));
  }

  // Warm-up pass: checks that the model runs at this input size and gives the output shapes.
  const cv::Mat blank(input_height_px, input_width_px, CV_8UC3, cv::Scalar::all(options.letterbox_pad_value));
  absl::StatusOr<std::vector<cv::Mat>> outputs = detector->Forward(
      cv::dnn::blobFromImage(blank, kPixelToUnitScale, cv::Size(), cv::Scalar(), options.swap_red_blue, false));
  if (!outputs.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "yolo detector: model '", options.model_path, "' does not run at ", input_width_px, "x", input_height_px,
        " (set input_width_px / input_height_px to its export size): ", outputs.status().message()));
  }
  if (options.layout == YoloOutputLayout::kAuto) {
    absl::StatusOr<YoloOutputLayout> layout = DetectLayout(*outputs, options);
    if (!layout.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("yolo detector: model '", options.model_path, "': ", layout.status().message()));
    }
    detector->layout_ = *layout;
  } else {
    detector->layout_ = options.layout;
  }
  std::vector<Candidate> ignored;
  if (absl::Status status =
          DecodeOutputs(*outputs, detector->layout_, options, input_width_px, input_height_px, &ignored);
      !status.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: model '", options.model_path, "': ", status.message()));
  }
  return detector;
}

YoloDetector::YoloDetector(const YoloDetectorOptions& options, cv::dnn::Net net, int input_width_px,
                           int input_height_px, bool letterbox)
    : options_(options),
      net_(std::move(net)),
      input_width_px_(input_width_px),
      input_height_px_(input_height_px),
      letterbox_(letterbox) {}

absl::StatusOr<std::vector<cv::Mat>> YoloDetector::Forward(const cv::Mat& blob) {
  std::vector<cv::Mat> outputs;
  try {
    net_.setInput(blob);
    net_.forward(outputs, output_names_);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("OpenCV DNN forward pass failed: ", e.what()));
  }
  return outputs;
}

absl::StatusOr<std::vector<Detection>> YoloDetector::Detect(const cv::Mat& bgr) {
  if (bgr.empty()) return absl::InvalidArgumentError("yolo detector: the image is empty");
  if (bgr.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        absl::StrCat("yolo detector: expected an 8-bit 3-channel BGR image (CV_8UC3), got ", bgr.channels(),
                     " channel(s) of depth ", bgr.depth(), " (OpenCV depth code; 0 = 8-bit unsigned)"));
  }
  const LetterboxTransform transform =
      ComputeLetterbox(bgr.cols, bgr.rows, input_width_px_, input_height_px_, letterbox_);
  cv::Mat blob;
  try {
    cv::Mat resized;
    cv::Mat input;
    cv::resize(bgr, resized, cv::Size(transform.resized_width_px, transform.resized_height_px), 0, 0, cv::INTER_LINEAR);
    const int pad_left = static_cast<int>(transform.pad_x_px);
    const int pad_top = static_cast<int>(transform.pad_y_px);
    cv::copyMakeBorder(resized, input, pad_top, input_height_px_ - transform.resized_height_px - pad_top, pad_left,
                       input_width_px_ - transform.resized_width_px - pad_left, cv::BORDER_CONSTANT,
                       cv::Scalar::all(options_.letterbox_pad_value));
    blob = cv::dnn::blobFromImage(input, kPixelToUnitScale, cv::Size(), cv::Scalar(), options_.swap_red_blue,
                                  /*crop=*/false);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("yolo detector: preparing the network input failed: ", e.what()));
  }
  absl::StatusOr<std::vector<cv::Mat>> outputs = Forward(blob);
  if (!outputs.ok()) return outputs.status();
  std::vector<Candidate> candidates;
  if (absl::Status status = DecodeOutputs(*outputs, layout_, options_, input_width_px_, input_height_px_, &candidates);
      !status.ok()) {
    return absl::InternalError(absl::StrCat("yolo detector: ", status.message()));
  }

  // Back to image pixels, clipped; then NMS per class (or across classes).
  const float image_width = static_cast<float>(bgr.cols);
  const float image_height = static_cast<float>(bgr.rows);
  std::map<int, std::vector<Detection>> by_group;
  for (const Candidate& c : candidates) {
    Detection d;
    d.x_min = std::clamp(static_cast<float>(transform.ToImageX(c.center_x_px - 0.5f * c.width_px)), 0.0f, image_width);
    d.x_max = std::clamp(static_cast<float>(transform.ToImageX(c.center_x_px + 0.5f * c.width_px)), 0.0f, image_width);
    d.y_min =
        std::clamp(static_cast<float>(transform.ToImageY(c.center_y_px - 0.5f * c.height_px)), 0.0f, image_height);
    d.y_max =
        std::clamp(static_cast<float>(transform.ToImageY(c.center_y_px + 0.5f * c.height_px)), 0.0f, image_height);
    d.confidence = c.confidence;
    d.class_id = c.class_id;
    if (!(d.x_max > d.x_min && d.y_max > d.y_min)) continue;  // outside the image, or NaN
    by_group[options_.class_agnostic_nms ? 0 : c.class_id].push_back(d);
  }
  std::vector<Detection> detections;
  for (const auto& [group, group_detections] : by_group) {
    std::vector<cv::Rect2d> rects;
    std::vector<float> scores;
    for (const Detection& d : group_detections) {
      rects.emplace_back(d.x_min, d.y_min, d.Width(), d.Height());
      scores.push_back(d.confidence);
    }
    std::vector<int> kept;
    cv::dnn::NMSBoxes(rects, scores, options_.confidence_threshold, options_.nms_iou_threshold, kept);
    for (int index : kept) detections.push_back(group_detections[index]);
  }
  std::sort(detections.begin(), detections.end(),
            [](const Detection& a, const Detection& b) { return a.confidence > b.confidence; });
  if (static_cast<int>(detections.size()) > options_.max_detections) detections.resize(options_.max_detections);
  return detections;
}

std::string YoloDetector::Name() const {
  return absl::StrCat("yolo(", YoloOutputLayoutName(layout_), ", ",
                      std::filesystem::path(options_.model_path).filename().string(), ", ", input_width_px_, "x",
                      input_height_px_, letterbox_ ? " letterbox" : " stretch", ")");
}

}  // namespace rackscan::detection
