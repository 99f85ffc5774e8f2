# services/navigation: per-vehicle modes, manual moves, exploration, safety, the gRPC adapter.
rackscan_add_library(rackscan_navigation_core
  SOURCES ego_image.cc move_planner.cc safety_monitor.cc
  DEPS rackscan_kinematics Eigen3::Eigen absl::status absl::statusor absl::strings absl::str_format)

add_subdirectory(explore)

rackscan_add_library(rackscan_navigation_controller
  SOURCES vehicle_controller.cc
  DEPS rackscan_navigation_core rackscan_exploration spdlog::spdlog)

rackscan_add_library(rackscan_navigation_service
  SOURCES navigation_service.cc
  DEPS rackscan_navigation_controller rackscan_server rackscan_sensing_client rackscan_sensing rackscan_common)

rackscan_add_executable(rackscan-navigation SOURCES navigation_main.cc DEPS rackscan_navigation_service)

rackscan_add_test(navigation_test SOURCES navigation_test.cc DEPS rackscan_navigation_controller)
