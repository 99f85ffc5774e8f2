# services/sensing: the one door for vehicle data.
rackscan_add_library(rackscan_sensing
  SOURCES frame_validator.cc frame_hub.cc frame_log.cc frame_import.cc
  DEPS rackscan_common rackscan_proto)

rackscan_add_library(rackscan_sensing_test_frames
  SOURCES test_frames.cc
  DEPS rackscan_common rackscan_proto)

rackscan_add_library(rackscan_sensing_service
  SOURCES sensing_service.cc
  DEPS rackscan_sensing rackscan_server)

rackscan_add_executable(rackscan-sensing SOURCES sensing_main.cc DEPS rackscan_sensing_service)
rackscan_add_executable(rackscan-replay SOURCES replay_main.cc DEPS rackscan_sensing rackscan_sensing_client
  absl::flags absl::flags_parse absl::flags_usage)
rackscan_add_executable(rackscan-import SOURCES import_main.cc DEPS rackscan_sensing absl::flags absl::flags_parse
  absl::flags_usage)

rackscan_add_test(sensing_unit_test
  SOURCES frame_validator_test.cc frame_hub_test.cc frame_log_test.cc frame_import_test.cc
  DEPS rackscan_sensing rackscan_sensing_test_frames)

rackscan_generate_protos(raw_relay_sources GRPC_FILES raw_relay.proto FILES raw_relay.proto)
add_library(rackscan_raw_relay_proto ${raw_relay_sources})
target_include_directories(rackscan_raw_relay_proto PUBLIC ${CMAKE_BINARY_DIR}/proto)
target_link_libraries(rackscan_raw_relay_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

rackscan_add_eval(rackscan_sensing_eval
  SOURCES sensing_eval.cc
  DEPS rackscan_sensing_service rackscan_sensing_client rackscan_sensing_test_frames rackscan_raw_relay_proto)
