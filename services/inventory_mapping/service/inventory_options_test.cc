// ResolveInventoryMappingOptions: the documented defaults, and a threshold given as 0 kept as 0.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "google/protobuf/text_format.h"
#include "services/inventory_mapping/service/inventory_service.h"

namespace rackscan::inventory {
namespace {

using ::testing::HasSubstr;

v1::InventoryMappingOptions Parse(const std::string& text) {
  v1::InventoryMappingOptions options;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &options)) << text;
  return options;
}

TEST(ResolveInventoryMappingOptionsTest, FillsTheDocumentedDefaults) {
  absl::StatusOr<v1::InventoryMappingOptions> resolved = ResolveInventoryMappingOptions(Parse(""));
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  EXPECT_DOUBLE_EQ(resolved->tracking_threshold(), 0.3);
  EXPECT_DOUBLE_EQ(resolved->detection_threshold(), 0.5);
  EXPECT_EQ(resolved->position_preset(), "high");
}

// Until 2026-12-25 `tracking_threshold: 0` ("no tracker") alone was taken for "not given" and the tracker ran at
// 0.3, and `detection_threshold: 0` silently became 0.5.
TEST(ResolveInventoryMappingOptionsTest, AZeroGivenIsKeptOrRefusedNeverReplaced) {
  absl::StatusOr<v1::InventoryMappingOptions> no_tracker =
      ResolveInventoryMappingOptions(Parse("tracking_threshold: 0"));
  ASSERT_TRUE(no_tracker.ok()) << no_tracker.status();
  EXPECT_DOUBLE_EQ(no_tracker->tracking_threshold(), 0.0);
  EXPECT_DOUBLE_EQ(no_tracker->detection_threshold(), 0.5);
  const absl::Status zero_td = ResolveInventoryMappingOptions(Parse("detection_threshold: 0")).status();
  EXPECT_EQ(zero_td.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(zero_td.message(), HasSubstr("detection_threshold"));
}

// Until 2026-12-25 a bad detector spec exited 1, after creating the database file, and an address that is no
// host:port was retried forever.
TEST(ResolveInventoryMappingOptionsTest, ABadDetectorSpecAndABadAddressAreBadOptions) {
  const absl::Status detector = ResolveInventoryMappingOptions(Parse("detector: \"magic\"")).status();
  EXPECT_EQ(detector.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(detector.message(), HasSubstr("detector: "));
  const absl::Status address = ResolveInventoryMappingOptions(Parse("sensing_address: \"nowhere\"")).status();
  EXPECT_THAT(address.message(), HasSubstr("sensing_address: 'nowhere'"));
}

}  // namespace
}  // namespace rackscan::inventory
