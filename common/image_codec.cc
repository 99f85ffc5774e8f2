#include "common/image_codec.h"

#include <cstring>
#include <vector>

#include <zlib.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace rackscan {
namespace {

// The message for an encoding this codec does not take, naming the number sent (an unknown one has no name).
std::string UnsupportedEncoding(v1::ImageEncoding encoding) {
  return absl::StrCat("image encoding ", static_cast<int>(encoding), " (",
                      v1::ImageEncoding_IsValid(encoding) ? v1::ImageEncoding_Name(encoding) : "unknown",
                      ") is not supported: use IMAGE_ENCODING_PNG, IMAGE_ENCODING_JPEG, IMAGE_ENCODING_RGB8 or "
                      "IMAGE_ENCODING_BGR8");
}

constexpr int kJpegQuality = 90;
constexpr int kPngCompression = 1;  // fast: frames are encoded at the camera rate
constexpr int kBytesPerRawPixel = 3;

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr size_t kPngIhdrBytes = 13;

uint32_t ReadBigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

absl::Status CheckPngStructure(const std::string& bytes, uint32_t width, uint32_t height) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t size = bytes.size();
  if (size < sizeof(kPngSignature) || std::memcmp(data, kPngSignature, sizeof(kPngSignature)) != 0) {
    return absl::InvalidArgumentError("image data is not a PNG (bad signature)");
  }
  size_t offset = sizeof(kPngSignature);
  bool first = true;
  bool have_idat = false;
  while (true) {
    if (size - offset < 12) return absl::InvalidArgumentError("PNG is truncated (no IEND chunk)");
    const uint32_t length = ReadBigEndian32(data + offset);
    if (length > size - offset - 12) return absl::InvalidArgumentError("PNG is truncated inside a chunk");
    const unsigned char* type = data + offset + 4;
    const uint32_t stored_crc = ReadBigEndian32(data + offset + 8 + length);
    const uint32_t crc = static_cast<uint32_t>(crc32(0L, type, 4 + length));
    if (crc != stored_crc) {
      return absl::InvalidArgumentError(absl::StrCat("PNG chunk ", std::string(reinterpret_cast<const char*>(type), 4),
                                                     " at byte ", offset, " fails its CRC (corrupted)"));
    }
    const std::string name(reinterpret_cast<const char*>(type), 4);
    if (first) {
      if (name != "IHDR" || length != kPngIhdrBytes) return absl::InvalidArgumentError("PNG does not start with IHDR");
      const uint32_t png_width = ReadBigEndian32(type + 4);
      const uint32_t png_height = ReadBigEndian32(type + 8);
      if (png_width != width || png_height != height) {
        return absl::InvalidArgumentError(absl::StrCat("image says ", width, "x", height, " but the PNG is ",
                                                       png_width, "x", png_height));
      }
      first = false;
    }
    if (name == "IDAT") have_idat = true;
    offset += 12 + length;
    if (name == "IEND") {
      if (!have_idat) return absl::InvalidArgumentError("PNG has no image data (IDAT)");
      if (offset != size) return absl::InvalidArgumentError("PNG has bytes after IEND");
      return absl::OkStatus();
    }
  }
}

absl::Status CheckJpegStructure(const std::string& bytes, uint32_t width, uint32_t height) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t size = bytes.size();
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) return absl::InvalidArgumentError("image data is not a JPEG");
  if (data[size - 2] != 0xFF || data[size - 1] != 0xD9) {
    return absl::InvalidArgumentError("JPEG is truncated (no end-of-image marker)");
  }
  size_t offset = 2;
  while (offset + 4 <= size) {
    if (data[offset] != 0xFF) return absl::InvalidArgumentError(absl::StrCat("JPEG has no marker at byte ", offset));
    const unsigned char marker = data[offset + 1];
    if (marker == 0xFF) {  // fill byte
      ++offset;
      continue;
    }
    const size_t length = (size_t{data[offset + 2]} << 8) | data[offset + 3];
    if (length < 2 || offset + 2 + length > size) return absl::InvalidArgumentError("JPEG is truncated in a header");
    const bool start_of_frame = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (start_of_frame) {
      if (length < 7) return absl::InvalidArgumentError("JPEG frame header is too short");
      const uint32_t jpeg_height = (uint32_t{data[offset + 5]} << 8) | data[offset + 6];
      const uint32_t jpeg_width = (uint32_t{data[offset + 7]} << 8) | data[offset + 8];
      if (jpeg_width != width || jpeg_height != height) {
        return absl::InvalidArgumentError(absl::StrCat("image says ", width, "x", height, " but the JPEG is ",
                                                       jpeg_width, "x", jpeg_height));
      }
      return absl::OkStatus();
    }
    if (marker == 0xDA) return absl::InvalidArgumentError("JPEG has a scan before its frame header");
    offset += 2 + length;
  }
  return absl::InvalidArgumentError("JPEG has no frame header");
}

}  // namespace

absl::Status ValidateImageStructure(const v1::Image& image, const ImageLimits& limits) {
  if (image.width() == 0 || image.height() == 0 || image.width() > limits.max_width ||
      image.height() > limits.max_height) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", image.width(), "x", image.height(),
                                                   " is outside 1x1..", limits.max_width, "x", limits.max_height));
  }
  switch (image.encoding()) {
    case v1::IMAGE_ENCODING_PNG:
      return CheckPngStructure(image.data(), image.width(), image.height());
    case v1::IMAGE_ENCODING_JPEG:
      return CheckJpegStructure(image.data(), image.width(), image.height());
    case v1::IMAGE_ENCODING_BGR8:
    case v1::IMAGE_ENCODING_RGB8: {
      const uint64_t expected = uint64_t{image.width()} * image.height() * kBytesPerRawPixel;
      if (image.data().size() != expected) {
        return absl::InvalidArgumentError(absl::StrCat("raw image of ", image.width(), "x", image.height(),
                                                       " needs ", expected, " bytes, got ", image.data().size()));
      }
      return absl::OkStatus();
    }
    default:
      return absl::InvalidArgumentError(
          UnsupportedEncoding(image.encoding()));
  }
}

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
          UnsupportedEncoding(image.encoding()));
  }
}

}  // namespace rackscan
