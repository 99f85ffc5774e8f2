#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_OPTIONS_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_OPTIONS_H_

// Options of the `yolo` detector backend (OpenCV DNN). A plain struct with no OpenCV in it, so that
// detector.h can hold it by value without pulling the DNN headers into every user.

#include <string>
#include <vector>

namespace rackscan::detection {

// How the network's output tensors are laid out. Every layout is decoded explicitly (yolo_detector.cc).
enum class YoloOutputLayout {
  // Chosen once, when the detector is created, from the model and the output shapes of a warm-up pass:
  //  - a Darknet model (config_path set) -> kDarknet;
  //  - ONNX whose outputs are all 5-D [1, na, H, W, K] -> kYoloV7Raw;
  //  - ONNX with a 3-D output [1, A, B] (the first one, if a decoded export also returns its raw heads):
  //    with num_classes set, B == 5 + nc -> kRowsWithObjectness, A == 4 + nc -> kYoloV8; without it
  //    A > B -> kRowsWithObjectness (N rows of K values), A < B -> kYoloV8 (real models have N >> K);
  //  - anything else is an INVALID_ARGUMENT naming the shapes; then set `layout` explicitly.
  kAuto = 0,
  // One output [1, N, 5 + nc]: rows (cx, cy, w, h, objectness, class scores...) with the box centre and size
  // in network-input pixels and scores already passed through a sigmoid. YOLOv5 exports and YOLOv7 exports
  // with the grid decode (`--grid`); confidence = objectness * class score.
  kRowsWithObjectness,
  // One raw head per stride, each [1, na, H, W, 5 + nc], holding logits: YOLOv7 (and YOLOv5) exports
  // without the grid decode. Decoded here: sigmoid, then xy = (2 s - 0.5 + cell) * stride and
  // wh = (2 s)^2 * anchor; confidence = objectness * class score.
  kYoloV7Raw,
  // One output [1, 4 + nc, N] (transposed, no objectness): columns (cx, cy, w, h, class scores...) in
  // network-input pixels. YOLOv8 exports; confidence = class score.
  kYoloV8,
  // Darknet cfg + weights through OpenCV's Darknet importer: one output per [yolo] layer, each [N, 5 + nc]
  // with (cx, cy, w, h) normalized to [0, 1] of the network input, objectness, and class scores that OpenCV
  // has already multiplied by the objectness (and zeroed below the layer's threshold, 0.2 in OpenCV 4.6).
  kDarknet,
};

// How an image is fitted to the network input. A model detects best when fed the way it was trained.
enum class ResizeMode {
  // kLetterbox for ONNX models (the YOLOv5/v7/v8 tools letterbox); for Darknet models kLetterbox only if the
  // cfg's [net] section says letter_box=1, else kStretch (Darknet's default resize).
  kAuto = 0,
  // Keep the aspect ratio; pad the rest with letterbox_pad_value, centred.
  kLetterbox,
  // Resize each axis to the input size (the aspect ratio changes).
  kStretch,
};

// Returns "auto", "rows_with_objectness", "yolov7_raw", "yolov8" or "darknet".
std::string YoloOutputLayoutName(YoloOutputLayout layout);

struct YoloDetectorOptions {
  // The model file: an ONNX export (*.onnx) or Darknet weights (*.weights, then config_path is the *.cfg).
  std::string model_path;
  // The Darknet *.cfg. Empty for ONNX models; non-empty selects the Darknet importer.
  std::string config_path;

  // Network input size in pixels. 0 = from the Darknet cfg's [net] width/height; for ONNX (whose input
  // size OpenCV 4.6 does not expose) 0 means kDefaultOnnxInputSizePx. Must be a multiple of the model's
  // largest stride (32 for the usual models); an ONNX export with a fixed input size needs exactly that size.
  int input_width_px = 0;
  int input_height_px = 0;
  static constexpr int kDefaultOnnxInputSizePx = 640;

  // How the image is fitted to the input. Boxes are mapped back to original image pixels either way.
  ResizeMode resize_mode = ResizeMode::kAuto;
  // Gray level (0..255, all three channels) of the letterbox padding; 114 as in the YOLOv5/v7/v8 tools.
  double letterbox_pad_value = 114.0;
  // The network expects RGB (true for YOLOv5/v7/v8 and Darknet models); the input image is BGR.
  bool swap_red_blue = true;

  // Detections scoring below this confidence (0..1; see the layouts for what confidence means) are dropped.
  float confidence_threshold = 0.25f;
  // Non-maximum suppression: a box overlapping a higher-scoring box of the same class (or of any class when
  // class_agnostic_nms) by more than this intersection-over-union is dropped.
  float nms_iou_threshold = 0.45f;
  bool class_agnostic_nms = false;
  // Class ids to keep (e.g. {2, 7} for COCO car and truck); empty keeps every class. Applied before NMS.
  std::vector<int> class_ids_to_keep;
  // At most this many detections per image, the highest-scoring ones.
  int max_detections = 300;

  YoloOutputLayout layout = YoloOutputLayout::kAuto;
  // Number of classes; 0 = inferred from the output shape. When set, auto-detection uses it to tell the
  // [1, N, 5 + nc] and [1, 4 + nc, N] layouts apart, and decoding checks it against the output shape.
  int num_classes = 0;

  // Anchors for kYoloV7Raw, one group per head from the smallest stride to the largest, each group
  // (w, h) pairs in network-input pixels. Empty = the YOLOv7 (and YOLOv5) P5 defaults:
  // {12,16, 19,36, 40,28}, {36,75, 76,55, 72,146}, {142,110, 192,243, 459,401} for strides 8, 16, 32.
  std::vector<std::vector<float>> anchors_px;
};

}  // namespace rackscan::detection

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_YOLO_OPTIONS_H_
