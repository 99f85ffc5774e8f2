# The contracts: C++ messages and gRPC stubs generated into build/proto, one library for all of them.
set(RACKSCAN_PROTO_FILES
  rackscan/v1/geometry.proto
  rackscan/v1/sensor.proto
  rackscan/v1/service_options.proto
  rackscan/v1/sensing.proto
  rackscan/v1/sensing_options.proto
  rackscan/v1/vehicle_detection.proto
  rackscan/v1/vehicle_detection_options.proto
  rackscan/v1/inventory_mapping.proto
  rackscan/v1/inventory_mapping_options.proto
  rackscan/v1/navigation.proto
  rackscan/v1/navigation_options.proto
  rackscan/v1/speech_intent.proto
  rackscan/v1/speech_intent_options.proto
)
# Service definitions get gRPC stubs; the others are messages only.
set(RACKSCAN_GRPC_PROTO_FILES
  rackscan/v1/sensing.proto
  rackscan/v1/vehicle_detection.proto
  rackscan/v1/inventory_mapping.proto
  rackscan/v1/navigation.proto
  rackscan/v1/speech_intent.proto
)

set(out_dir ${CMAKE_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${out_dir})

# rackscan_generate_protos(OUT_VAR GRPC_FILES FILES...): runs protoc (+ the gRPC plugin for GRPC_FILES).
# Callable from any folder: paths are relative to the calling folder, outputs land in build/proto.
function(rackscan_generate_protos out_var)
  cmake_parse_arguments(ARG "" "" "GRPC_FILES;FILES" ${ARGN})
  set(out_dir ${CMAKE_BINARY_DIR}/proto)
  get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)
  set(generated)
  foreach(proto ${ARG_FILES})
    string(REGEX REPLACE "\\.proto$" "" stem ${proto})
    set(outputs ${out_dir}/${stem}.pb.cc ${out_dir}/${stem}.pb.h)
    set(grpc_args)
    if(proto IN_LIST ARG_GRPC_FILES)
      list(APPEND outputs ${out_dir}/${stem}.grpc.pb.cc ${out_dir}/${stem}.grpc.pb.h)
      set(grpc_args --grpc_out=${out_dir} --plugin=protoc-gen-grpc=${grpc_cpp_plugin})
    endif()
    add_custom_command(
      OUTPUT ${outputs}
      COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${out_dir} ${grpc_args}
              ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} protobuf::protoc
      COMMENT "protoc ${proto}"
      VERBATIM)
    list(APPEND generated ${outputs})
  endforeach()
  set(${out_var} ${generated} PARENT_SCOPE)
endfunction()

rackscan_generate_protos(generated_sources GRPC_FILES ${RACKSCAN_GRPC_PROTO_FILES} FILES ${RACKSCAN_PROTO_FILES})
add_library(rackscan_proto ${generated_sources})
target_include_directories(rackscan_proto PUBLIC ${out_dir})
target_link_libraries(rackscan_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# Clients of gRPC's own protocols. The health client is safe anywhere; the reflection client only in binaries
# that do not link grpc++_reflection (see the proto file).
rackscan_generate_protos(health_sources GRPC_FILES grpc/health/v1/health.proto FILES grpc/health/v1/health.proto)
add_library(rackscan_health_client_proto ${health_sources})
target_include_directories(rackscan_health_client_proto PUBLIC ${out_dir})
target_link_libraries(rackscan_health_client_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
rackscan_generate_protos(reflection_sources GRPC_FILES grpc/reflection/v1alpha/reflection.proto
  FILES grpc/reflection/v1alpha/reflection.proto)
add_library(rackscan_reflection_client_proto ${reflection_sources})
target_include_directories(rackscan_reflection_client_proto PUBLIC ${out_dir})
target_link_libraries(rackscan_reflection_client_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)


# Lints the contracts with buf when it is installed (deploy/install_deps.sh installs it from npm).
find_program(BUF_PROGRAM buf HINTS ${CMAKE_SOURCE_DIR}/deploy/node_modules/.bin)
if(BUF_PROGRAM)
  add_test(NAME proto_buf_lint COMMAND ${BUF_PROGRAM} lint WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(proto_buf_lint PROPERTIES LABELS unit)
else()
  message(WARNING "buf was not found (deploy/install_deps.sh installs it with npm, which this machine lacks): "
                  "the proto_buf_lint test is not registered and the contracts are not linted")
endif()
