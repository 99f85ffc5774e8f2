# rackscan: target-based build. Every source list is explicit (no GLOB).
# C is enabled on purpose: PCL's VTK dependency asks FindMPI for MPI::MPI_C, which only exists when C is on.
cmake_minimum_required(VERSION 3.25)
project(rackscan VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Warnings as errors on project code only; third-party headers come in as SYSTEM includes.
set(RACKSCAN_WARNINGS -Wall -Wextra -Werror)

# Where the tests find the public test data (read in place, never copied into the repo).
set(RACKSCAN_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Public test data")
if(NOT EXISTS "${RACKSCAN_SHARED_DATA_DIR}")
  message(WARNING "RACKSCAN_SHARED_DATA_DIR (${RACKSCAN_SHARED_DATA_DIR}) does not exist: the tests that read the "
                  "public test data (KITTI labels, the YOLO model, tracking references) will fail; set it to the "
                  "folder that holds them")
endif()

enable_testing()
# Dependencies, all from Debian 12 (deploy/install_deps.sh). PCL and Torch are found here but linked only by
# the targets that need them, so their slow headers stay out of every other translation unit.
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED cpp-httplib)
find_package(PCL 1.13 REQUIRED COMPONENTS common filters sample_consensus segmentation search kdtree)
find_package(Torch REQUIRED)

# PCL and Torch as interface targets, linked only where needed.
add_library(rackscan_pcl INTERFACE)
target_include_directories(rackscan_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_compile_definitions(rackscan_pcl INTERFACE ${PCL_DEFINITIONS})
target_link_libraries(rackscan_pcl INTERFACE ${PCL_LIBRARIES})
add_library(rackscan_torch INTERFACE)
target_include_directories(rackscan_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_libraries(rackscan_torch INTERFACE ${TORCH_LIBRARIES})

# rackscan_add_library(NAME SOURCES ... DEPS ...): a project library with project warnings.
function(rackscan_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${RACKSCAN_WARNINGS})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
endfunction()

# rackscan_add_executable(NAME SOURCES ... DEPS ...): a binary in build/bin.
function(rackscan_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${RACKSCAN_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

# rackscan_add_test(NAME SOURCES ... DEPS ... LABEL unit|integration|eval|e2e [TIMEOUT s]): a GoogleTest
# binary registered with ctest under its label. Tests find public data through RACKSCAN_SHARED_DATA_DIR and
# binaries through RACKSCAN_BIN_DIR; ::testing::TempDir() is TEST_TMPDIR, a directory of the test's own in the
# build tree (build/Testing/tmp/NAME), so what a test leaves behind is never in /tmp.
function(rackscan_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_options(${name} PRIVATE ${RACKSCAN_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest_main)
  add_test(NAME ${name} COMMAND ${name})
  set(test_tmpdir ${CMAKE_BINARY_DIR}/Testing/tmp/${name})
  file(MAKE_DIRECTORY ${test_tmpdir})
  set_tests_properties(${name} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "RACKSCAN_SHARED_DATA_DIR=${RACKSCAN_SHARED_DATA_DIR};RACKSCAN_BIN_DIR=${CMAKE_BINARY_DIR}/bin;RACKSCAN_SOURCE_DIR=${CMAKE_SOURCE_DIR};TEST_TMPDIR=${test_tmpdir}")
endfunction()

# rackscan_add_eval(NAME SOURCES ... DEPS ...): one subcommand area of build/bin/rackscan-eval. The sources
# register their subcommand with RACKSCAN_EVAL_SUBCOMMAND (tests/eval/eval_registry.h); an OBJECT library
# keeps the registration from being dropped by the linker.
function(rackscan_add_eval name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} OBJECT ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${RACKSCAN_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/proto)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} rackscan_eval_framework)
  set_property(GLOBAL APPEND PROPERTY RACKSCAN_EVAL_AREAS ${name})
endfunction()

# rackscan_add_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark binary in build/bin (not a ctest).
function(rackscan_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  rackscan_add_executable(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
endfunction()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(services)
add_subdirectory(clients)
add_subdirectory(tests)
