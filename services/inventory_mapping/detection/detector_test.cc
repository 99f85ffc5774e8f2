#include "services/inventory_mapping/detection/detector.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace rackscan::detection {
namespace {

using ::testing::HasSubstr;

TEST(CreateDetectorTest, AnUnknownBackendIsInvalidAndTheMessageListsTheKnownOnes) {
  DetectorOptions options;
  options.backend = "ssd";
  absl::StatusOr<std::unique_ptr<BoxDetector>> detector = CreateDetector(options);
  ASSERT_FALSE(detector.ok());
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(detector.status().message(), HasSubstr("'ssd'"));
  EXPECT_THAT(detector.status().message(), HasSubstr("known backends: yolo"));
}

TEST(CreateDetectorTest, TheYoloBackendReportsMissingModelFiles) {
  DetectorOptions options;
  options.backend = "yolo";
  options.yolo.model_path = "/nonexistent/model.onnx";
  absl::StatusOr<std::unique_ptr<BoxDetector>> detector = CreateDetector(options);
  ASSERT_FALSE(detector.ok());
  EXPECT_EQ(detector.status().code(), absl::StatusCode::kNotFound);

  options.yolo.model_path = "";
  EXPECT_EQ(CreateDetector(options).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(KnownDetectorBackendsTest, ListsYolo) { EXPECT_THAT(KnownDetectorBackends(), ::testing::Contains("yolo")); }

TEST(ParseDetectorSpecTest, ReadsOnnxAndDarknetForms) {
  absl::StatusOr<DetectorOptions> onnx = ParseDetectorSpec("yolo:/models/yolov8n.onnx");
  ASSERT_TRUE(onnx.ok()) << onnx.status();
  EXPECT_EQ(onnx->backend, "yolo");
  EXPECT_EQ(onnx->yolo.model_path, "/models/yolov8n.onnx");
  EXPECT_TRUE(onnx->yolo.config_path.empty());

  absl::StatusOr<DetectorOptions> darknet = ParseDetectorSpec("yolo:a.cfg:a.weights");
  ASSERT_TRUE(darknet.ok()) << darknet.status();
  EXPECT_EQ(darknet->yolo.config_path, "a.cfg");
  EXPECT_EQ(darknet->yolo.model_path, "a.weights");
}

TEST(ParseDetectorSpecTest, RejectsUnknownBackendsAndMalformedSpecs) {
  for (const char* spec : {"", "yolo", "yolo:", "yolo:a.cfg:", "yolo:a:b:c", "ssd:model.onnx"}) {
    absl::StatusOr<DetectorOptions> options = ParseDetectorSpec(spec);
    ASSERT_FALSE(options.ok()) << "accepted '" << spec << "'";
    EXPECT_EQ(options.status().code(), absl::StatusCode::kInvalidArgument);
  }
  EXPECT_THAT(ParseDetectorSpec("ssd:model.onnx").status().message(), HasSubstr("known backends: yolo"));
}

}  // namespace
}  // namespace rackscan::detection
