# Integration tests: real binaries on loopback ports.
rackscan_add_library(rackscan_test_process
  SOURCES test_process.cc
  DEPS absl::status absl::statusor absl::strings GTest::gtest)

rackscan_add_executable(rackscan-bootstrap-test-server
  SOURCES bootstrap_test_server_main.cc
  DEPS rackscan_server)

rackscan_add_test(bootstrap_server_test
  SOURCES bootstrap_server_test.cc
  DEPS rackscan_test_process rackscan_reflection_client_proto ${HTTPLIB_LIBRARIES}
  LABEL integration)
target_include_directories(bootstrap_server_test SYSTEM PRIVATE ${HTTPLIB_INCLUDE_DIRS})
add_dependencies(bootstrap_server_test rackscan-bootstrap-test-server rackscan-probe)

rackscan_add_test(sensing_integration_test
  SOURCES sensing_integration_test.cc
  DEPS rackscan_test_process rackscan_sensing_client rackscan_sensing_test_frames
  LABEL integration)
add_dependencies(sensing_integration_test rackscan-sensing rackscan-replay rackscan-probe)

rackscan_add_test(sim_vehicle_test
  SOURCES sim_vehicle_test.cc
  DEPS rackscan_test_process rackscan_sensing_client rackscan_common nlohmann_json::nlohmann_json
  LABEL integration)
add_dependencies(sim_vehicle_test rackscan-sensing rackscan-sim)

rackscan_add_test(inventory_integration_test
  SOURCES inventory_integration_test.cc
  DEPS rackscan_test_process rackscan_proto ${OpenCV_LIBS} SQLite::SQLite3
  LABEL integration TIMEOUT 600)
add_dependencies(inventory_integration_test rackscan-sensing rackscan-sim rackscan-inventory-mapping)

rackscan_add_test(clients_integration_test
  SOURCES clients_integration_test.cc
  DEPS rackscan_test_process rackscan_proto nlohmann_json::nlohmann_json
  LABEL integration)
# rackscan-navigation is used when it is built (the whole-project build makes it); the test skips that part
# otherwise, so it does not depend on it here.
add_dependencies(clients_integration_test rackscan-wms rackscan-operator rackscan-inventory-mapping)

rackscan_add_test(vehicle_detection_integration_test
  SOURCES vehicle_detection_integration_test.cc
  DEPS rackscan_test_process rackscan_common rackscan_vehicle_detection_testing
  LABEL integration TIMEOUT 180)
add_dependencies(vehicle_detection_integration_test rackscan-vehicle-detection rackscan-sensing rackscan-sim)

rackscan_add_test(speech_integration_test
  SOURCES speech_integration_test.cc
  DEPS rackscan_test_process rackscan_proto rackscan_speech ${HTTPLIB_LIBRARIES}
  LABEL integration TIMEOUT 300)
target_include_directories(speech_integration_test SYSTEM PRIVATE ${HTTPLIB_INCLUDE_DIRS})
add_dependencies(speech_integration_test rackscan-speech-intent rackscan-inventory-mapping rackscan-operator)

rackscan_add_test(navigation_integration_test
  SOURCES navigation_integration_test.cc
  DEPS rackscan_test_process rackscan_proto
  LABEL integration)
add_dependencies(navigation_integration_test rackscan-sensing rackscan-sim rackscan-navigation)
