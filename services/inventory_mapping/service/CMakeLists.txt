# services/inventory_mapping/service: the gRPC adapter and rackscan-inventory-mapping.
rackscan_add_library(rackscan_inventory_service
  SOURCES inventory_service.cc map_renderer.cc
  DEPS rackscan_inventory_pipeline rackscan_rack_face_coverage rackscan_inventory_store rackscan_server rackscan_sensing_client rackscan_common
       ${OpenCV_LIBS})

rackscan_add_executable(rackscan-inventory-mapping SOURCES inventory_main.cc DEPS rackscan_inventory_service)
