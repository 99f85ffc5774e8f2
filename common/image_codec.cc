#include "common/image_codec.h"

#include <cstring>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

constexpr int kJpegQuality = 90;
constexpr int kPngCompression = 1;  // fast: frames are encoded at the camera rate
constexpr int kBytesPerRawPixel = 3;

}  // namespace

absl::StatusOr<v1::Image> EncodeImage(const cv::Mat& bgr, v1::ImageEncoding encoding, const std::string& frame) {
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    return absl::InvalidArgumentError("image to encode must be a non-empty 8-bit 3-channel BGR matrix");
  }
  v1::Image image;
  image.set_frame(frame);
  image.set_encoding(encoding);
  image.set_width(bgr.cols);
  image.set_height(bgr.rows);
  switch (encoding) {
    case v1::IMAGE_ENCODING_PNG:
    case v1::IMAGE_ENCODING_JPEG: {
      std::vector<uchar> buffer;
      const bool png = encoding == v1::IMAGE_ENCODING_PNG;
      const std::vector<int> params = png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, kPngCompression}
                                          : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, kJpegQuality};
      if (!cv::imencode(png ? ".png" : ".jpg", bgr, buffer, params)) {
        return absl::InternalError("OpenCV failed to encode the image");
      }
      image.set_data(buffer.data(), buffer.size());
      return image;
    }
    case v1::IMAGE_ENCODING_BGR8:
    case v1::IMAGE_ENCODING_RGB8: {
      cv::Mat ordered;
      if (encoding == v1::IMAGE_ENCODING_RGB8) {
        cv::cvtColor(bgr, ordered, cv::COLOR_BGR2RGB);
      } else {
        ordered = bgr.isContinuous() ? bgr : bgr.clone();
      }
      image.set_data(ordered.data, ordered.total() * ordered.elemSize());
      return image;
    }
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("cannot encode an image as ", v1::ImageEncoding_Name(encoding)));
  }
}

absl::StatusOr<cv::Mat> DecodeImage(const v1::Image& image, const ImageLimits& limits) {
  if (image.width() == 0 || image.height() == 0 || image.width() > limits.max_width ||
      image.height() > limits.max_height) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", image.width(), "x", image.height(),
                                                   " is outside 1x1..", limits.max_width, "x", limits.max_height));
  }
  switch (image.encoding()) {
    case v1::IMAGE_ENCODING_PNG:
    case v1::IMAGE_ENCODING_JPEG: {
      if (image.data().empty()) return absl::InvalidArgumentError("image data is empty");
      const cv::Mat encoded(1, static_cast<int>(image.data().size()), CV_8UC1,
                            const_cast<char*>(image.data().data()));
      cv::Mat decoded;
      try {
        decoded = cv::imdecode(encoded, cv::IMREAD_COLOR);
      } catch (const cv::Exception& error) {
        return absl::InvalidArgumentError(absl::StrCat("image does not decode: ", error.what()));
      }
      if (decoded.empty()) {
        return absl::InvalidArgumentError(absl::StrCat("image data is not a valid ",
                                                       v1::ImageEncoding_Name(image.encoding()), " (truncated?)"));
      }
      if (static_cast<uint32_t>(decoded.cols) != image.width() ||
          static_cast<uint32_t>(decoded.rows) != image.height()) {
        return absl::InvalidArgumentError(absl::StrCat("image says ", image.width(), "x", image.height(),
                                                       " but decodes to ", decoded.cols, "x", decoded.rows));
      }
      return decoded;
    }
    case v1::IMAGE_ENCODING_BGR8:
    case v1::IMAGE_ENCODING_RGB8: {
      const uint64_t expected = uint64_t{image.width()} * image.height() * kBytesPerRawPixel;
      if (image.data().size() != expected) {
        return absl::InvalidArgumentError(absl::StrCat("raw image of ", image.width(), "x", image.height(),
                                                       " needs ", expected, " bytes, got ", image.data().size()));
      }
      cv::Mat raw(static_cast<int>(image.height()), static_cast<int>(image.width()), CV_8UC3);
      std::memcpy(raw.data, image.data().data(), expected);
      if (image.encoding() == v1::IMAGE_ENCODING_RGB8) cv::cvtColor(raw, raw, cv::COLOR_RGB2BGR);
      return raw;
    }
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("image encoding ", v1::ImageEncoding_Name(image.encoding()), " is not supported"));
  }
}

}  // namespace rackscan
