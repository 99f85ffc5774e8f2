# services/inventory_mapping/tracking: ByteTrack multi-object tracking of 2D boxes (paper III.D).
rackscan_add_library(rackscan_tracking
  SOURCES byte_tracker.cc kalman_box_filter.cc linear_assignment.cc mot_format.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings absl::str_format)

# Reader of the ByteTrack regression data (../shared/data/bytetrack_palace), for tests and the benchmark.
rackscan_add_library(rackscan_tracking_palace_data
  SOURCES palace_reference_data.cc
  DEPS rackscan_tracking nlohmann_json::nlohmann_json absl::strings)

rackscan_add_test(byte_tracker_test
  SOURCES byte_tracker_test.cc
  DEPS rackscan_tracking rackscan_tracking_palace_data
  LABEL unit)

rackscan_add_test(kalman_box_filter_test
  SOURCES kalman_box_filter_test.cc
  DEPS rackscan_tracking
  LABEL unit)

rackscan_add_test(linear_assignment_test
  SOURCES linear_assignment_test.cc
  DEPS rackscan_tracking
  LABEL unit)

rackscan_add_test(mot_format_test
  SOURCES mot_format_test.cc
  DEPS rackscan_tracking
  LABEL unit)

# rackscan-eval track (docs/EVAL.md).
rackscan_add_eval(rackscan_tracking_eval
  SOURCES track_eval.cc
  DEPS rackscan_tracking nlohmann_json::nlohmann_json)

# Runs build/bin/rackscan-eval, so building this test builds the eval tool first.
rackscan_add_test(track_eval_test
  SOURCES track_eval_test.cc
  DEPS rackscan_tracking_palace_data rackscan_eval_process nlohmann_json::nlohmann_json absl::strings
  LABEL integration)
add_dependencies(track_eval_test rackscan-eval)

rackscan_add_benchmark(tracking_benchmark
  SOURCES tracking_benchmark.cc
  DEPS rackscan_tracking rackscan_tracking_palace_data)
