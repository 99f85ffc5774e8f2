# services/simulator: the warehouse digital twin.
add_subdirectory(camera)


# World generation, routes and the lidar ray caster: no OpenCV, no gRPC.
rackscan_add_library(rackscan_sim_world
  SOURCES
    lidar.cc
    ray_caster.cc
    route_path.cc
    world.cc
  DEPS absl::status absl::statusor absl::strings absl::str_format absl::span Eigen3::Eigen
       nlohmann_json::nlohmann_json)

rackscan_add_test(sim_world_test
  SOURCES route_path_test.cc world_test.cc
  DEPS rackscan_sim_world
  LABEL unit)
rackscan_add_test(sim_lidar_test
  SOURCES lidar_test.cc ray_caster_test.cc
  DEPS rackscan_sim_world
  LABEL unit)

# The simulator library: AGVs, traffic, sensors and ground truth, stepped in-process (no gRPC).
rackscan_add_library(rackscan_simulator
  SOURCES
    simulator.cc
    vehicles.cc
  DEPS rackscan_sim_world rackscan_sim_camera rackscan_kinematics ${OpenCV_LIBS} nlohmann_json::nlohmann_json)

rackscan_add_test(simulator_test
  SOURCES simulator_test.cc vehicles_test.cc
  DEPS rackscan_simulator
  LABEL unit)

# rackscan-eval sim: writes frames (PNG, lidar .bin, ground truth JSON) and prints the figures.
rackscan_add_eval(rackscan_sim_eval
  SOURCES sim_eval.cc
  DEPS rackscan_simulator ${OpenCV_LIBS})

rackscan_add_benchmark(simulator_benchmark
  SOURCES simulator_benchmark.cc
  DEPS rackscan_simulator)
add_subdirectory(vehicle)
