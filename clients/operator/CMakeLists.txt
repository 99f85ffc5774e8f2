rackscan_add_executable(rackscan-operator
  SOURCES operator_main.cc
  DEPS rackscan_cli_common rackscan_proto nlohmann_json::nlohmann_json absl::strings absl::str_format)
