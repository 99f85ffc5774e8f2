#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BOX_DECODING_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BOX_DECODING_H_

// Turning the BoxNet output (builtin_model.h) into boxes in image pixels: heatmap peaks (3x3 local maxima
// of the score) above a threshold, their size and offset, then greedy NMS.

#include <vector>

#include <torch/torch.h>

#include "services/inventory_mapping/detection/detector.h"

namespace rackscan::detection::builtin {

struct DecodeOptions {
  float confidence_threshold = 0.35f;  // score in [0, 1]
  float nms_iou_threshold = 0.5f;
  int max_detections = 100;
  // The image the boxes are reported in (the net input is this image stretched to 320x240).
  int image_width_px = 640;
  int image_height_px = 480;
};

// output: 1 x kNetOutputChannels x H x W (raw net output). Returns boxes clipped to the image, sorted by
// descending confidence, class_id 0.
std::vector<Detection> DecodeBoxes(const torch::Tensor& output, const DecodeOptions& options);

// Greedy non-maximum suppression: keeps detections in descending confidence, dropping any whose IoU with
// an already kept one exceeds iou_threshold. Returns them sorted by descending confidence.
std::vector<Detection> NonMaximumSuppression(std::vector<Detection> detections, float iou_threshold);

}  // namespace rackscan::detection::builtin

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_DETECTION_BUILTIN_BOX_DECODING_H_
