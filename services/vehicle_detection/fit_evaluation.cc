#include "services/vehicle_detection/fit_evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "services/vehicle_detection/ground_segmentation.h"
#include "services/vehicle_detection/vehicle_fitter.h"

namespace rackscan::vehicle_detection {
namespace {

constexpr int kCsvColumns = 7;
constexpr double kDegPerRad = 180.0 / M_PI;

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

absl::StatusOr<PointCloud> ReadPointFile(const std::string& path, int fields) {
  if (fields != 4 && fields != 5) {
    return absl::InvalidArgumentError(absl::StrCat("--point-fields must be 4 or 5, got ", fields));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open point file '", path, "'"));
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t record = static_cast<size_t>(fields) * sizeof(float);
  if (bytes.empty()) return absl::InvalidArgumentError(absl::StrCat("point file '", path, "' is empty"));
  if (bytes.size() % record != 0) {
    return absl::InvalidArgumentError(absl::StrCat("point file '", path, "' has ", bytes.size(),
                                                   " bytes, not a whole number of ", record,
                                                   "-byte records; check --point-fields"));
  }
  PointCloud cloud;
  cloud.frame = "lidar";
  const size_t n = bytes.size() / record;
  cloud.points.resize(n);
  if (fields == 5) cloud.rings.resize(n);
  for (size_t i = 0; i < n; ++i) {
    float values[5];
    std::memcpy(values, bytes.data() + i * record, record);  // Little-endian host assumed (x86, ARM).
    if (!std::isfinite(values[0]) || !std::isfinite(values[1]) || !std::isfinite(values[2])) {
      return absl::InvalidArgumentError(absl::StrCat("point ", i, " of '", path, "' is not finite"));
    }
    cloud.points[i] = CloudPoint{values[0], values[1], values[2], values[3]};
    if (fields == 5) cloud.rings[i] = static_cast<int32_t>(values[4]);
  }
  return cloud;
}

absl::StatusOr<std::vector<Cuboid>> ReadBoxCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open box file '", path, "'"));
  std::string line;
  if (!std::getline(in, line) || absl::StripAsciiWhitespace(line) != "x,y,z,length,width,height,yaw") {
    return absl::InvalidArgumentError(
        absl::StrCat("box file '", path, "' must start with the header x,y,z,length,width,height,yaw"));
  }
  std::vector<Cuboid> boxes;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    const std::vector<std::string> columns = absl::StrSplit(line, ',');
    if (static_cast<int>(columns.size()) != kCsvColumns) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": expected ", kCsvColumns,
                                                     " columns, got ", columns.size()));
    }
    double v[kCsvColumns];
    for (int c = 0; c < kCsvColumns; ++c) {
      if (!absl::SimpleAtod(absl::StripAsciiWhitespace(columns[c]), &v[c]) || !std::isfinite(v[c])) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", line_number, ": column ", c + 1, " ('", columns[c], "') is not a number"));
      }
    }
    if (v[3] <= 0.0 || v[4] <= 0.0 || v[5] <= 0.0) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": length, width and height must be > 0"));
    }
    Cuboid box;
    box.center_m = Eigen::Vector3d(v[0], v[1], v[2]);
    box.size_m = Eigen::Vector3d(v[3], v[4], v[5]);
    box.yaw_rad = v[6];
    boxes.push_back(box);
  }
  return boxes;
}

absl::StatusOr<FitEvaluation> EvaluateFits(const PointCloud& cloud_lidar, const std::vector<Cuboid>& boxes,
                                           const FitEvaluationOptions& options) {
  if (cloud_lidar.empty()) return absl::InvalidArgumentError("the point cloud is empty");
  if (boxes.empty()) return absl::InvalidArgumentError("no boxes to fit");
  const absl::Status valid = ValidateOptions(options.detector);
  if (!valid.ok()) return valid;
  GroundSegmentationOptions ground_options = options.detector.ground;
  ground_options.ground_z_at_origin_m = -options.sensor_height_m;
  absl::StatusOr<GroundSegmentation> ground = SegmentGround(cloud_lidar, ground_options);
  if (!ground.ok()) return ground.status();
  const VehicleFitter fitter(VirtualScanType::kImproved, options.detector.model, options.detector.scaling_series);

  FitEvaluation evaluation;
  std::vector<double> center_errors;
  std::vector<double> yaw_errors;
  uint64_t seed = options.detector.seed;
  for (const Cuboid& box : boxes) {
    BoxFitResult result;
    result.truth = box;
    const Pose2 box_pose{box.center_m.x(), box.center_m.y(), box.yaw_rad};
    const Pose2 box_from_lidar = box_pose.Inverse();
    const double hx = 0.5 * box.size_m.x() + options.box_margin_m;
    const double hy = 0.5 * box.size_m.y() + options.box_margin_m;
    const double z_low = box.center_m.z() - 0.5 * box.size_m.z() - options.box_margin_m;
    const double z_high = box.center_m.z() + 0.5 * box.size_m.z() + options.box_margin_m;
    ScanEvidence evidence;
    for (size_t i = 0; i < cloud_lidar.size(); ++i) {
      if (ground->labels[i] != PointLabel::kObstacle) continue;
      const CloudPoint& p = cloud_lidar.points[i];
      if (p.z < z_low || p.z > z_high) continue;
      const Eigen::Vector2d local = box_from_lidar.Apply(Eigen::Vector2d(p.x, p.y));
      if (std::abs(local.x()) <= hx && std::abs(local.y()) <= hy) evidence.points_map_m.emplace_back(p.x, p.y);
    }
    result.points = static_cast<int>(evidence.points_map_m.size());
    if (result.points >= options.min_points) {
      ThinPoints(options.detector.model.max_points, &evidence.points_map_m);
      const VehicleFit fit = fitter.FitCluster(evidence, evidence.points_map_m, seed++);
      result.fit = fit.pose_map;
      result.fitted = true;
      result.center_error_m = std::hypot(fit.pose_map.x_m - box.center_m.x(), fit.pose_map.y_m - box.center_m.y());
      result.yaw_error_deg = std::abs(WrapAngleRad(2.0 * (fit.pose_map.yaw_rad - box.yaw_rad))) / 2.0 * kDegPerRad;
      center_errors.push_back(result.center_error_m);
      yaw_errors.push_back(result.yaw_error_deg);
      ++evaluation.fitted_boxes;
    }
    evaluation.boxes.push_back(result);
  }
  evaluation.median_center_error_m = Median(center_errors);
  evaluation.median_yaw_error_deg = Median(yaw_errors);
  return evaluation;
}

}  // namespace rackscan::vehicle_detection
