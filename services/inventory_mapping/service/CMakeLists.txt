# services/inventory_mapping/service: the gRPC adapter and rackscan-inventory-mapping.
# Reading a stored session back into map objects (no gRPC).
rackscan_add_library(rackscan_inventory_session_map
  SOURCES session_map.cc
  DEPS rackscan_map_creator rackscan_inventory_store)

rackscan_add_test(inventory_session_map_test
  SOURCES session_map_test.cc
  DEPS rackscan_inventory_session_map
  LABEL unit)

# Writing a session's frame batches in order, keeping the ones the store refuses for a while (no gRPC).
rackscan_add_library(rackscan_frame_batch_writer
  SOURCES frame_batch_writer.cc
  DEPS rackscan_inventory_store)

rackscan_add_test(frame_batch_writer_test
  SOURCES frame_batch_writer_test.cc
  DEPS rackscan_frame_batch_writer SQLite::SQLite3
  LABEL unit)

rackscan_add_library(rackscan_inventory_service
  SOURCES inventory_service.cc map_renderer.cc
  DEPS rackscan_inventory_session_map rackscan_frame_batch_writer rackscan_inventory_pipeline rackscan_rack_face_coverage rackscan_inventory_store rackscan_server rackscan_sensing_client rackscan_common
       ${OpenCV_LIBS})

rackscan_add_executable(rackscan-inventory-mapping SOURCES inventory_main.cc DEPS rackscan_inventory_service)

rackscan_add_test(map_renderer_test
  SOURCES map_renderer_test.cc
  DEPS rackscan_inventory_service
  LABEL unit)

rackscan_add_test(inventory_options_test
  SOURCES inventory_options_test.cc
  DEPS rackscan_inventory_service
  LABEL unit)
