# services/inventory_mapping/detection: the box detector interface, its factory and the yolo backend
# (OpenCV DNN), plus KITTI label reading and precision/recall matching for evaluation. No gRPC.
add_subdirectory(builtin)
rackscan_add_library(rackscan_detection
  SOURCES detector.cc yolo_detector.cc box_matching.cc kitti_label.cc
  DEPS rackscan_builtin_detector absl::status absl::statusor absl::strings ${OpenCV_LIBS})

# The evaluation-only oracle: degraded simulator ground truth (never a service default).
rackscan_add_library(rackscan_oracle_detector
  SOURCES oracle_detector.cc
  DEPS rackscan_detection absl::status absl::statusor absl::strings)
rackscan_add_test(oracle_detector_test SOURCES oracle_detector_test.cc DEPS rackscan_oracle_detector LABEL unit)

rackscan_add_eval(rackscan_detection_eval
  SOURCES detect_eval.cc
  DEPS rackscan_detection rackscan_oracle_detector rackscan_builtin_sim_frames nlohmann_json::nlohmann_json)

rackscan_add_benchmark(detector_benchmark
  SOURCES detector_benchmark.cc
  DEPS rackscan_detection)

rackscan_add_test(detector_test SOURCES detector_test.cc DEPS rackscan_detection LABEL unit)
rackscan_add_test(box_matching_test SOURCES box_matching_test.cc DEPS rackscan_detection LABEL unit)
rackscan_add_test(kitti_label_test SOURCES kitti_label_test.cc DEPS rackscan_detection LABEL unit)
# The real yolo-fastest model on the real KITTI image (shared data, read in place).
rackscan_add_test(yolo_detector_kitti_test SOURCES yolo_detector_kitti_test.cc DEPS rackscan_detection LABEL unit)
# `rackscan-eval detect` run as a process (needs the rackscan-eval binary).
rackscan_add_test(detect_eval_test SOURCES detect_eval_test.cc DEPS rackscan_eval_process nlohmann_json::nlohmann_json
  LABEL integration)
add_dependencies(detect_eval_test rackscan-eval)

# The ONNX layout tests generate their models with testdata/make_onnx_models.py, which needs a python3 with
# the onnx and numpy packages (Debian python3-onnx, python3-numpy). Debian's /usr/bin/python3 is preferred:
# a python3 earlier on PATH (pyenv, venv) usually lacks the Debian packages.
if(NOT RACKSCAN_DETECTION_PYTHON3)
  foreach(candidate /usr/bin/python3 python3)
    find_program(candidate_path NAMES ${candidate} NO_CACHE)
    if(candidate_path)
      execute_process(COMMAND ${candidate_path} -c "import onnx, numpy"
        RESULT_VARIABLE import_result OUTPUT_QUIET ERROR_QUIET)
      if(import_result EQUAL 0)
        set(RACKSCAN_DETECTION_PYTHON3 ${candidate_path} CACHE FILEPATH "python3 with onnx + numpy for detection tests")
        break()
      endif()
    endif()
    unset(candidate_path)
  endforeach()
endif()
if(NOT RACKSCAN_DETECTION_PYTHON3)
  message(WARNING "detection: no python3 with the onnx and numpy packages; yolo_detector_onnx_test will fail "
                  "until python3-onnx and python3-numpy are installed (deploy/install_deps.sh)")
  set(detection_python3 python3)
else()
  set(detection_python3 ${RACKSCAN_DETECTION_PYTHON3})
endif()
rackscan_add_test(yolo_detector_onnx_test SOURCES yolo_detector_onnx_test.cc DEPS rackscan_detection LABEL unit)
target_compile_definitions(yolo_detector_onnx_test PRIVATE
  RACKSCAN_DETECTION_PYTHON3="${detection_python3}"
  RACKSCAN_DETECTION_TESTDATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
target_compile_definitions(detector_benchmark PRIVATE
  RACKSCAN_BENCHMARK_SHARED_DATA_DIR="${RACKSCAN_SHARED_DATA_DIR}")
