#include "services/inventory_mapping/detection/kitti_label.h"

#include <fstream>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace rackscan::detection {
namespace {

constexpr size_t kKittiLabelFields = 15;

}  // namespace

absl::StatusOr<std::vector<KittiObject>> ParseKittiLabels(const std::string& text) {
  std::vector<KittiObject> objects;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    const std::vector<absl::string_view> fields = absl::StrSplit(line, ' ', absl::SkipWhitespace());
    if (fields.empty()) continue;
    if (fields.size() < kKittiLabelFields) {
      return absl::InvalidArgumentError(absl::StrCat("KITTI label line ", line_number, " has ", fields.size(),
                                                     " fields, expected ", kKittiLabelFields,
                                                     " (type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry)"));
    }
    KittiObject object;
    object.type = std::string(fields[0]);
    float box[4];
    bool ok = absl::SimpleAtof(fields[1], &object.truncated) && absl::SimpleAtoi(fields[2], &object.occluded);
    for (int i = 0; i < 4 && ok; ++i) ok = absl::SimpleAtof(fields[4 + i], &box[i]);
    if (!ok) {
      return absl::InvalidArgumentError(
          absl::StrCat("KITTI label line ", line_number, " has an unparsable number: '", line, "'"));
    }
    object.box.x_min = box[0];
    object.box.y_min = box[1];
    object.box.x_max = box[2];
    object.box.y_max = box[3];
    object.box.confidence = 1.0f;
    if (!(object.box.x_max >= object.box.x_min && object.box.y_max >= object.box.y_min)) {
      return absl::InvalidArgumentError(
          absl::StrCat("KITTI label line ", line_number, " has a box with right < left or bottom < top"));
    }
    objects.push_back(std::move(object));
  }
  return objects;
}

absl::StatusOr<std::vector<KittiObject>> ReadKittiLabels(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read KITTI label file '", path, "'"));
  std::stringstream contents;
  contents << in.rdbuf();
  return ParseKittiLabels(contents.str());
}

}  // namespace rackscan::detection
