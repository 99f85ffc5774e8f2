rackscan_add_executable(rackscan-probe
  SOURCES probe_main.cc
  DEPS rackscan_client_channel rackscan_health_client_proto absl::flags absl::flags_parse absl::flags_usage)
