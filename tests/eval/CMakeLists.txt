# build/bin/rackscan-eval: one binary, one subcommand per area. Areas add themselves with rackscan_add_eval.
rackscan_add_library(rackscan_eval_framework
  SOURCES eval_args.cc eval_registry.cc
  DEPS absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json)

# Runs rackscan-eval as a process, for the tests of the subcommands' command-line contract.
rackscan_add_library(rackscan_eval_process SOURCES eval_process.cc)

get_property(eval_areas GLOBAL PROPERTY RACKSCAN_EVAL_AREAS)
rackscan_add_executable(rackscan-eval
  SOURCES eval_main.cc
  DEPS rackscan_eval_framework rackscan_common ${eval_areas})

rackscan_add_test(eval_args_test
  SOURCES eval_args_test.cc
  DEPS rackscan_eval_framework
  LABEL unit)
