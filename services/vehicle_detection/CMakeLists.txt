# services/vehicle_detection: the likelihood-field dynamic vehicle detector (no gRPC in it).
rackscan_add_library(rackscan_vehicle_detection
  SOURCES
    constant_velocity_filter.cc
    fit_evaluation.cc
    ground_segmentation.cc
    likelihood_field_model.cc
    measurement_model.cc
    object_clustering.cc
    options.cc
    scaling_series.cc
    scan_differencing.cc
    track_duplicates.cc
    vehicle_detector.cc
    vehicle_fitter.cc
    virtual_scan.cc
    virtual_scan_ray_model.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings)

# Synthetic lidar scans with known truth, for tests, the benchmark and the fit evaluation's test.
rackscan_add_library(rackscan_vehicle_detection_testing
  SOURCES synthetic_scan.cc
  DEPS rackscan_vehicle_detection)

rackscan_add_test(vehicle_detection_test
  SOURCES
    constant_velocity_filter_test.cc
    ground_segmentation_test.cc
    likelihood_field_model_test.cc
    scaling_series_test.cc
    track_duplicates_test.cc
    vehicle_detector_test.cc
    vehicle_fitter_test.cc
    virtual_scan_test.cc
  DEPS rackscan_vehicle_detection rackscan_vehicle_detection_testing
  LABEL unit TIMEOUT 60)

# The pipeline at 2 x 64 x 1024 points against PCL's EuclideanClusterExtraction (PCL only here).
rackscan_add_benchmark(vehicle_detection_benchmark
  SOURCES vehicle_detection_benchmark.cc
  DEPS rackscan_vehicle_detection rackscan_vehicle_detection_testing rackscan_pcl)

# rackscan-eval fit (docs/EVAL.md).
rackscan_add_eval(rackscan_vehicle_detection_eval
  SOURCES fit_eval.cc
  DEPS rackscan_vehicle_detection nlohmann_json::nlohmann_json)

rackscan_add_test(vehicle_detection_fit_eval_test
  SOURCES fit_evaluation_test.cc
  DEPS rackscan_vehicle_detection rackscan_vehicle_detection_testing nlohmann_json::nlohmann_json
  LABEL eval TIMEOUT 60)
add_dependencies(vehicle_detection_fit_eval_test rackscan-eval)
add_subdirectory(service)
