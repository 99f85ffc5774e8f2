# common/: what every service uses.

# Geometry, point clouds, codecs, options loading, logging: no gRPC runtime needed beyond the messages.
rackscan_add_library(rackscan_common
  SOURCES
    cloud_codec.cc
    config_loader.cc
    image_codec.cc
    logging.cc
    proto_geometry.cc
    vehicle_id.cc
  DEPS rackscan_proto Eigen3::Eigen absl::status absl::statusor absl::strings spdlog::spdlog
       opencv_core opencv_imgproc opencv_imgcodecs ZLIB::ZLIB)

# The gRPC edge: status conversion, server bootstrap, metrics, the shared command line.
rackscan_add_library(rackscan_server
  SOURCES
    metrics.cc
    open_streams.cc
    server_bootstrap.cc
    service_main.cc
    status_conversion.cc
  DEPS rackscan_common rackscan_proto gRPC::grpc++ gRPC::grpc++_reflection ${HTTPLIB_LIBRARIES}
       absl::flags absl::flags_parse absl::flags_usage)
target_include_directories(rackscan_server SYSTEM PUBLIC ${HTTPLIB_INCLUDE_DIRS})

# The channel every rackscan client opens to a rackscan service.
rackscan_add_library(rackscan_client_channel SOURCES client_channel.cc DEPS gRPC::grpc++)

# Sensing clients with reconnect and backoff, for every consumer and publisher of frames.
rackscan_add_library(rackscan_sensing_client
  SOURCES sensing_client.cc
  DEPS rackscan_client_channel rackscan_proto gRPC::grpc++ spdlog::spdlog absl::status absl::strings)

rackscan_add_test(common_logging_test SOURCES logging_test.cc DEPS rackscan_common)
rackscan_add_test(common_codec_test SOURCES cloud_codec_test.cc image_codec_test.cc proto_geometry_test.cc
  DEPS rackscan_common)
rackscan_add_test(common_config_test SOURCES config_loader_test.cc server_options_test.cc
  DEPS rackscan_server)
rackscan_add_test(common_status_test SOURCES status_conversion_test.cc metrics_test.cc DEPS rackscan_server)
add_subdirectory(kinematics)
