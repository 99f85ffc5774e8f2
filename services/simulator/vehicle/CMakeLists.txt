# services/simulator/vehicle: the simulator as a vehicle on the wire (rackscan-sim).
rackscan_add_library(rackscan_sim_vehicle
  SOURCES sim_frame_converter.cc
  DEPS rackscan_simulator rackscan_common rackscan_proto)

rackscan_add_executable(rackscan-sim
  SOURCES sim_vehicle_main.cc
  DEPS rackscan_sim_vehicle rackscan_sensing rackscan_sensing_client rackscan_server absl::flags absl::flags_parse absl::flags_usage)

rackscan_add_test(sim_frame_converter_test
  SOURCES sim_frame_converter_test.cc
  DEPS rackscan_sim_vehicle rackscan_sensing)
