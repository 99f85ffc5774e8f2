// rackscan-eval fit --points FILE --point-fields 4|5 --boxes FILE.csv [--length L --width W]
//                   [--sensor-height H] [--seed S] [--json]
// Fits the likelihood-field vehicle model to the real scan points inside each given box (grown by 1 m) and
// reports the centre and yaw error per box and in summary (docs/EVAL.md).

#include <iostream>

#include "nlohmann/json.hpp"
#include "services/vehicle_detection/fit_evaluation.h"
#include "tests/eval/eval_registry.h"

namespace rackscan::vehicle_detection {
namespace {

int Fail(const std::string& message) {
  std::cerr << "rackscan-eval fit: " << message << "\n";
  return 1;
}

int RunFitEval(const eval::EvalArgs& args) {
  const std::string points_path = args.GetString("points", "");
  const std::string boxes_path = args.GetString("boxes", "");
  const auto fields = args.GetInt("point-fields", 4);
  FitEvaluationOptions options;
  const auto length = args.GetDouble("length", options.detector.model.length_m);
  const auto width = args.GetDouble("width", options.detector.model.width_m);
  const auto sensor_height = args.GetDouble("sensor-height", options.sensor_height_m);
  const auto seed = args.GetSeed("seed", static_cast<int64_t>(options.detector.seed));
  const bool json = args.GetBool("json");
  for (const absl::Status& status : {fields.status(), length.status(), width.status(), sensor_height.status(),
                                     seed.status(), args.Finish()}) {
    if (!status.ok()) return Fail(std::string(status.message()));
  }
  if (points_path.empty() || boxes_path.empty()) return Fail("--points FILE and --boxes FILE.csv are required");
  options.detector.model.length_m = *length;
  options.detector.model.width_m = *width;
  options.detector.seed = static_cast<uint64_t>(*seed);
  options.sensor_height_m = *sensor_height;

  absl::StatusOr<PointCloud> cloud = ReadPointFile(points_path, static_cast<int>(*fields));
  if (!cloud.ok()) return Fail(std::string(cloud.status().message()));
  absl::StatusOr<std::vector<Cuboid>> boxes = ReadBoxCsv(boxes_path);
  if (!boxes.ok()) return Fail(std::string(boxes.status().message()));
  std::cerr << "rackscan-eval fit: " << cloud->size() << " points, " << boxes->size() << " boxes\n";
  absl::StatusOr<FitEvaluation> evaluation = EvaluateFits(*cloud, *boxes, options);
  if (!evaluation.ok()) return Fail(std::string(evaluation.status().message()));
  if (evaluation->fitted_boxes == 0) return Fail("no box held enough points to fit");

  nlohmann::json per_box = nlohmann::json::array();
  for (const BoxFitResult& box : evaluation->boxes) {
    nlohmann::json entry = {{"x", box.truth.center_m.x()}, {"y", box.truth.center_m.y()},
                            {"yaw", box.truth.yaw_rad},      {"points", box.points},
                            {"fitted", box.fitted}};
    if (box.fitted) {
      entry["fit_x"] = box.fit.x_m;
      entry["fit_y"] = box.fit.y_m;
      entry["fit_yaw"] = box.fit.yaw_rad;
      entry["center_error_m"] = box.center_error_m;
      entry["yaw_error_deg"] = box.yaw_error_deg;
    }
    per_box.push_back(entry);
  }
  const nlohmann::json summary = {{"boxes", static_cast<int>(evaluation->boxes.size())},
                                  {"fitted_boxes", evaluation->fitted_boxes},
                                  {"median_center_error_m", evaluation->median_center_error_m},
                                  {"median_yaw_error_deg", evaluation->median_yaw_error_deg},
                                  {"length_m", *length},
                                  {"width_m", *width},
                                  {"seed", *seed},
                                  {"per_box", per_box}};
  if (json) {
    std::cout << summary.dump() << "\n";
  } else {
    std::cout << "boxes " << summary["boxes"] << ", fitted " << evaluation->fitted_boxes
              << ", median centre error " << evaluation->median_center_error_m << " m, median yaw error "
              << evaluation->median_yaw_error_deg << " deg\n";
  }
  return 0;
}

}  // namespace
}  // namespace rackscan::vehicle_detection

RACKSCAN_EVAL_SUBCOMMAND("fit", "fit the vehicle model to points inside given boxes; centre and yaw error",
                         rackscan::vehicle_detection::RunFitEval);
