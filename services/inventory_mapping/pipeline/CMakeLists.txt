# services/inventory_mapping/pipeline: Algorithm 1 end to end (detector -> tracker -> depth -> map creator).
rackscan_add_library(rackscan_inventory_pipeline
  SOURCES inventory_pipeline.cc
  DEPS rackscan_detection rackscan_tracking rackscan_depth rackscan_map_creator rackscan_inventory_store)

rackscan_add_eval(rackscan_inventory_eval
  SOURCES inventory_eval.cc
  DEPS rackscan_inventory_pipeline rackscan_map_scoring rackscan_oracle_detector rackscan_simulator rackscan_sim_exploration
       nlohmann_json::nlohmann_json)

# The evaluation in short form: 70 simulated seconds of one route, as a process.
rackscan_add_test(inventory_eval_test SOURCES inventory_eval_test.cc DEPS rackscan_eval_process nlohmann_json::nlohmann_json
  LABEL eval)
add_dependencies(inventory_eval_test rackscan-eval)

rackscan_add_test(inventory_pipeline_test SOURCES inventory_pipeline_test.cc DEPS rackscan_inventory_pipeline)
