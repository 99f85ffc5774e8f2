rackscan_add_library(rackscan_cli_common
  SOURCES cli_common.cc
  DEPS rackscan_client_channel gRPC::grpc++ absl::status absl::statusor absl::strings absl::str_format)

rackscan_add_test(cli_common_test
  SOURCES cli_common_test.cc
  DEPS rackscan_cli_common
  LABEL unit)
