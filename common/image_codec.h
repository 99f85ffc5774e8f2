#ifndef RACKSCAN_COMMON_IMAGE_CODEC_H_
#define RACKSCAN_COMMON_IMAGE_CODEC_H_

// rackscan.v1.Image <-> cv::Mat (8-bit BGR, OpenCV's order). Decoding rejects malformed input with
// INVALID_ARGUMENT: unknown encoding, sizes outside the limits, raw data of the wrong length, PNG/JPEG that
// does not decode, or a decoded size that differs from the stated one.

#include <cstdint>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "rackscan/v1/sensor.pb.h"

namespace rackscan {

struct ImageLimits {
  uint32_t max_width = 4096;
  uint32_t max_height = 4096;
};

// `bgr` must be CV_8UC3. PNG and JPEG compress; RGB8 and BGR8 copy raw rows.
absl::StatusOr<v1::Image> EncodeImage(const cv::Mat& bgr, v1::ImageEncoding encoding, const std::string& frame);

absl::StatusOr<cv::Mat> DecodeImage(const v1::Image& image, const ImageLimits& limits = ImageLimits());

// Checks an image without decoding its pixels, in time linear in its bytes and far cheaper than DecodeImage:
// the stated size within the limits; raw: the byte count; PNG: signature, IHDR first with the stated size,
// every chunk's CRC, at least one IDAT, IEND last; JPEG: SOI, a frame header (SOF) with the stated size
// before the first scan, EOI last. Catches truncation, corruption and size lies; a crafted deflate or
// entropy stream with valid checksums is only caught by DecodeImage.
absl::Status ValidateImageStructure(const v1::Image& image, const ImageLimits& limits = ImageLimits());

}  // namespace rackscan

#endif  // RACKSCAN_COMMON_IMAGE_CODEC_H_
