#include "common/image_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rackscan {
namespace {

using ::testing::HasSubstr;

cv::Mat Gradient(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) image.at<cv::Vec3b>(v, u) = cv::Vec3b(u % 256, v % 256, (u + v) % 256);
  }
  return image;
}

TEST(ImageCodecTest, RoundTripsPngAndRawExactly) {
  const cv::Mat original = Gradient(64, 48);
  for (v1::ImageEncoding encoding : {v1::IMAGE_ENCODING_PNG, v1::IMAGE_ENCODING_BGR8, v1::IMAGE_ENCODING_RGB8}) {
    const auto encoded = EncodeImage(original, encoding, "camera_front");
    ASSERT_TRUE(encoded.ok()) << encoded.status();
    EXPECT_EQ(encoded->width(), 64u);
    EXPECT_EQ(encoded->frame(), "camera_front");
    const auto decoded = DecodeImage(*encoded);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(cv::norm(*decoded, original, cv::NORM_INF), 0.0) << v1::ImageEncoding_Name(encoding);
  }
}

TEST(ImageCodecTest, JpegIsClose) {
  const cv::Mat original = Gradient(64, 48);
  const auto decoded = DecodeImage(*EncodeImage(original, v1::IMAGE_ENCODING_JPEG, "c"));
  ASSERT_TRUE(decoded.ok());
  EXPECT_LT(cv::norm(*decoded, original, cv::NORM_L1) / original.total() / 3, 8.0);
}

TEST(ImageCodecTest, RejectsTruncatedPng) {
  auto encoded = EncodeImage(Gradient(64, 48), v1::IMAGE_ENCODING_PNG, "c");
  ASSERT_TRUE(encoded.ok());
  encoded->mutable_data()->resize(encoded->data().size() / 2);
  const auto decoded = DecodeImage(*encoded);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ImageCodecTest, AnUnknownEncodingIsNamedByItsNumber) {
  auto encoded = EncodeImage(Gradient(8, 6), v1::IMAGE_ENCODING_PNG, "c");
  ASSERT_TRUE(encoded.ok());
  encoded->set_encoding(static_cast<v1::ImageEncoding>(77));
  const auto decoded = DecodeImage(*encoded);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("image encoding 77 (unknown) is not supported"));
}

TEST(ImageCodecTest, RejectsGarbageBytes) {
  v1::Image image;
  image.set_encoding(v1::IMAGE_ENCODING_JPEG);
  image.set_width(10);
  image.set_height(10);
  image.set_data("not a jpeg at all");
  EXPECT_EQ(DecodeImage(image).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ImageCodecTest, RejectsStatedSizeThatDiffersFromDecodedSize) {
  auto encoded = EncodeImage(Gradient(64, 48), v1::IMAGE_ENCODING_PNG, "c");
  ASSERT_TRUE(encoded.ok());
  encoded->set_width(640);
  const auto decoded = DecodeImage(*encoded);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("decodes to 64x48"));
}

TEST(ImageCodecTest, RejectsRawOfWrongLengthAndAbsurdSizes) {
  auto encoded = EncodeImage(Gradient(8, 8), v1::IMAGE_ENCODING_BGR8, "c");
  ASSERT_TRUE(encoded.ok());
  encoded->mutable_data()->pop_back();
  EXPECT_EQ(DecodeImage(*encoded).status().code(), absl::StatusCode::kInvalidArgument);

  v1::Image huge;
  huge.set_encoding(v1::IMAGE_ENCODING_BGR8);
  huge.set_width(100000);
  huge.set_height(100000);
  EXPECT_EQ(DecodeImage(huge).status().code(), absl::StatusCode::kInvalidArgument);

  v1::Image unspecified;
  unspecified.set_width(1);
  unspecified.set_height(1);
  EXPECT_EQ(DecodeImage(unspecified).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ImageCodecTest, EncodeRejectsWrongMatrixType) {
  const cv::Mat gray(4, 4, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(EncodeImage(gray, v1::IMAGE_ENCODING_PNG, "c").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rackscan

namespace rackscan {
namespace {

TEST(ImageStructureTest, AcceptsWhatDecodesAndRejectsWhatDoesNot) {
  const cv::Mat original(48, 64, CV_8UC3, cv::Scalar(10, 200, 30));
  for (v1::ImageEncoding encoding : {v1::IMAGE_ENCODING_PNG, v1::IMAGE_ENCODING_JPEG, v1::IMAGE_ENCODING_BGR8}) {
    auto encoded = EncodeImage(original, encoding, "c");
    ASSERT_TRUE(encoded.ok());
    EXPECT_TRUE(ValidateImageStructure(*encoded).ok()) << v1::ImageEncoding_Name(encoding);
    v1::Image truncated = *encoded;
    truncated.mutable_data()->resize(truncated.data().size() - 5);
    EXPECT_EQ(ValidateImageStructure(truncated).code(), absl::StatusCode::kInvalidArgument);
    v1::Image lying = *encoded;
    lying.set_height(47);
    EXPECT_EQ(ValidateImageStructure(lying).code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(ImageStructureTest, PngWithAFlippedByteFailsItsCrc) {
  auto encoded = EncodeImage(cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)), v1::IMAGE_ENCODING_PNG, "c");
  ASSERT_TRUE(encoded.ok());
  (*encoded->mutable_data())[encoded->data().size() / 2] ^= 0x40;
  const absl::Status status = ValidateImageStructure(*encoded);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(status.message()).find("CRC"), std::string::npos);
}

}  // namespace
}  // namespace rackscan
