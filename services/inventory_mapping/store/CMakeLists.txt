# services/inventory_mapping/store: count sessions and the inventory map persisted in SQLite, and the queries
# behind the WMS API. No gRPC here; the service adapter converts to and from the proto messages.
# Layout and expected-count parsing on its own (no SQLite), also for vehicle detection's keep-out zones.
rackscan_add_library(rackscan_warehouse_layout
  SOURCES warehouse_layout.cc
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json absl::status absl::statusor absl::strings absl::str_format
       absl::time)

# The inventory API's request grammar on its own (no SQLite), also for the speech service's warehouse option.
rackscan_add_library(rackscan_request_syntax
  SOURCES request_syntax.cc
  DEPS absl::status absl::statusor absl::strings)

rackscan_add_library(rackscan_inventory_store
  SOURCES
    inventory_schema.cc
    inventory_store.cc
    sqlite_connection.cc
  DEPS rackscan_common rackscan_request_syntax rackscan_warehouse_layout SQLite::SQLite3 Eigen3::Eigen nlohmann_json::nlohmann_json absl::status absl::statusor absl::strings
       absl::str_format absl::time)

rackscan_add_test(inventory_store_test
  SOURCES inventory_store_test.cc
  DEPS rackscan_inventory_store
  LABEL unit
  TIMEOUT 120)

rackscan_add_benchmark(inventory_store_benchmark
  SOURCES inventory_store_benchmark.cc
  DEPS rackscan_inventory_store)
