# services/inventory_mapping/detection/builtin: the learned single-class box detector ("builtin" backend),
# its libtorch network, simulator training data and the trainer. No gRPC.

# Labelled simulator frames (training and scoring); no libtorch.
rackscan_add_library(rackscan_builtin_sim_frames
  SOURCES sim_frames.cc
  DEPS rackscan_simulator absl::status absl::statusor absl::strings ${OpenCV_LIBS})

# The net, its weights file and the output decoding. Uses only headers of rackscan_detection (Detection,
# BoxDetector) so that rackscan_detection's factory can link this library without a cycle.
rackscan_add_library(rackscan_builtin_detector
  SOURCES builtin_model.cc box_decoding.cc builtin_detector.cc
  DEPS rackscan_torch absl::status absl::statusor absl::strings ${OpenCV_LIBS})
target_compile_definitions(rackscan_builtin_detector PRIVATE
  RACKSCAN_BUILTIN_DETECTOR_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/model")

rackscan_add_library(rackscan_builtin_trainer
  SOURCES trainer.cc
  DEPS rackscan_builtin_detector rackscan_builtin_sim_frames rackscan_detection absl::str_format)

rackscan_add_executable(rackscan-train-detector
  SOURCES train_detector_main.cc
  DEPS rackscan_builtin_trainer absl::strings)

rackscan_add_test(builtin_detector_test
  SOURCES builtin_detector_test.cc
  DEPS rackscan_builtin_detector rackscan_builtin_sim_frames rackscan_detection
  LABEL unit)

rackscan_add_benchmark(builtin_detector_benchmark
  SOURCES builtin_detector_benchmark.cc
  DEPS rackscan_builtin_detector rackscan_builtin_sim_frames)
