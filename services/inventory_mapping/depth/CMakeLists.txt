# services/inventory_mapping/depth: lidar-to-camera depth image, per-track depth crops, back-projection
# (paper III.D, Fig. 4; Algorithm 1 lines 5, 7, 8, 10).
rackscan_add_library(rackscan_depth
  SOURCES depth_crop.cc lidar_depth_projector.cc pinhole_intrinsics.cc
  DEPS Eigen3::Eigen ${OpenCV_LIBS} absl::status absl::statusor absl::strings)

rackscan_add_test(lidar_depth_projector_test
  SOURCES lidar_depth_projector_test.cc
  DEPS rackscan_depth
  LABEL unit)

rackscan_add_test(depth_crop_test
  SOURCES depth_crop_test.cc
  DEPS rackscan_depth
  LABEL unit)

rackscan_add_benchmark(depth_benchmark
  SOURCES depth_benchmark.cc
  DEPS rackscan_depth)
