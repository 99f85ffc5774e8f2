# services/inventory_mapping/scoring: an inventory map scored against ground-truth boxes.
rackscan_add_library(rackscan_map_scoring SOURCES map_scoring.cc DEPS Eigen3::Eigen rackscan_tracking absl::statusor)
rackscan_add_test(map_scoring_test SOURCES map_scoring_test.cc DEPS rackscan_map_scoring LABEL unit)
rackscan_add_eval(rackscan_score_map_eval
  SOURCES score_map_eval.cc
  DEPS rackscan_map_scoring nlohmann_json::nlohmann_json absl::strings absl::statusor)
