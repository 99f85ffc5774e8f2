# services/vehicle_detection/service: the gRPC service over the detector library.
rackscan_add_library(rackscan_vehicle_detection_service
  SOURCES vehicle_detection_service.cc
  DEPS rackscan_vehicle_detection rackscan_warehouse_layout rackscan_server spdlog::spdlog)

rackscan_add_executable(rackscan-vehicle-detection
  SOURCES vehicle_detection_main.cc
  DEPS rackscan_vehicle_detection_service rackscan_sensing_client)

# rackscan-eval vehicles (README.md, "The vehicles evaluation"): the simulator library in process.
rackscan_add_eval(rackscan_vehicles_eval
  SOURCES ../vehicles_eval.cc
  DEPS rackscan_vehicle_detection rackscan_simulator nlohmann_json::nlohmann_json ${OpenCV_LIBS})
if(RACKSCAN_VDETSVC_EVAL_STAGING)
  # A driver with only this subcommand, so it can be run without building every area's evaluation.
  rackscan_add_executable(rackscan-eval-vehicles-staging
    SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/eval_main.cc
    DEPS rackscan_eval_framework rackscan_vehicles_eval)
endif()

rackscan_add_test(vehicle_detection_service_test
  SOURCES vehicle_detection_service_test.cc
  DEPS rackscan_vehicle_detection_service rackscan_vehicle_detection_testing
  LABEL unit TIMEOUT 60)

rackscan_add_test(vehicles_eval_test
  SOURCES vehicles_eval_test.cc
  DEPS rackscan_eval_process nlohmann_json::nlohmann_json
  LABEL eval TIMEOUT 120)
add_dependencies(vehicles_eval_test rackscan-eval)
