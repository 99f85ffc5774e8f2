# services/inventory_mapping/map: the 3D map creator of the inventory paper (III.E, Algorithm 1) as a library:
# per-track point-cloud objects, SOR / passthrough / vertical SAC plane filters, certain and uncertain
# objects, cuboids, overlap merging. Eigen + PCL (only in the .cc files); no gRPC, no SQLite.
rackscan_add_library(rackscan_map_creator
  SOURCES map_creator.cc map_creator_options.cc plane_ransac.cc statistical_outlier_removal.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings)
# PCL stays out of the public interface: map_creator.h has no PCL include.
target_link_libraries(rackscan_map_creator PRIVATE rackscan_pcl)
# The plane fit sums as PCL does, step by step; a fused multiply-add would round differently.
set_source_files_properties(plane_ransac.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# Ray-cast boxes, camera and "lidar points inside the 2D box", for the tests and the benchmark only.
rackscan_add_library(rackscan_map_synthetic_scene
  SOURCES synthetic_scene.cc
  DEPS rackscan_map_creator Eigen3::Eigen)

rackscan_add_test(map_creator_test
  SOURCES map_creator_test.cc
  DEPS rackscan_map_creator rackscan_map_synthetic_scene
  LABEL unit)

# Checks the SOR against pcl::StatisticalOutlierRemoval, so it links PCL itself.
rackscan_add_test(statistical_outlier_removal_test
  SOURCES statistical_outlier_removal_test.cc
  DEPS rackscan_map_creator rackscan_map_synthetic_scene rackscan_pcl
  LABEL unit)

# Checks the RANSAC plane fit against pcl::SACSegmentation, so it links PCL itself.
rackscan_add_test(plane_ransac_test
  SOURCES plane_ransac_test.cc
  DEPS rackscan_map_creator rackscan_pcl
  LABEL unit)

rackscan_add_benchmark(map_creator_benchmark
  SOURCES map_creator_benchmark.cc
  DEPS rackscan_map_creator rackscan_map_synthetic_scene rackscan_pcl)

# Rack face coverage of a session (how much of the layout's faces the cameras have looked at).
rackscan_add_library(rackscan_rack_face_coverage
  SOURCES rack_face_coverage.cc
  DEPS rackscan_depth Eigen3::Eigen absl::status absl::statusor absl::strings)

rackscan_add_test(rack_face_coverage_test
  SOURCES rack_face_coverage_test.cc
  DEPS rackscan_rack_face_coverage
  LABEL unit)
