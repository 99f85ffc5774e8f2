# services/navigation: per-vehicle modes, manual moves, exploration, safety, the gRPC adapter.
rackscan_add_library(rackscan_navigation_core
  SOURCES ego_image.cc move_planner.cc obstacle_memory.cc safety_monitor.cc stopped_vehicle_memory.cc
  DEPS rackscan_kinematics Eigen3::Eigen absl::status absl::statusor absl::strings absl::str_format)

add_subdirectory(explore)

rackscan_add_library(rackscan_navigation_controller
  SOURCES vehicle_controller.cc
  DEPS rackscan_navigation_core rackscan_exploration spdlog::spdlog)

# Exploration in the 3D simulator through the controller (what `rackscan-eval explore --world 3d` runs).
rackscan_add_library(rackscan_sim_exploration
  SOURCES sim_exploration.cc
  DEPS rackscan_navigation_controller rackscan_exploration_core rackscan_simulator rackscan_rack_face_coverage
       rackscan_vehicle_detection)

rackscan_add_library(rackscan_navigation_service
  SOURCES navigation_service.cc
  DEPS rackscan_navigation_controller rackscan_server rackscan_sensing_client rackscan_sensing rackscan_common)

rackscan_add_executable(rackscan-navigation SOURCES navigation_main.cc DEPS rackscan_navigation_service)

rackscan_add_test(navigation_test SOURCES navigation_test.cc obstacle_memory_test.cc stopped_vehicle_memory_test.cc DEPS rackscan_navigation_controller)

rackscan_add_test(sim_exploration_test SOURCES sim_exploration_test.cc DEPS rackscan_sim_exploration LABEL eval)

rackscan_add_benchmark(navigation_benchmark SOURCES navigation_benchmark.cc DEPS rackscan_sim_exploration)
