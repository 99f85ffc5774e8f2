# services/simulator/camera: the simulator's camera renderer (CPU z-buffer rasterizer, no gRPC).
rackscan_add_library(rackscan_sim_camera
  SOURCES camera_renderer.cc triangle_rasterizer.cc surface_textures.cc
  DEPS Eigen3::Eigen ${OpenCV_LIBS} absl::status absl::statusor absl::strings absl::str_format)
# The per-pixel loops use std::sqrt on values that are never negative; without errno handling GCC inlines and
# vectorises it. (Validation uses std::isfinite, which this flag does not affect.)
target_compile_options(rackscan_sim_camera PRIVATE -fno-math-errno)

# A self-contained aisle scene (racks, boxes, floor lines, walls) for the renderer's tests, benchmark and demo.
rackscan_add_library(rackscan_sim_camera_test_scene
  SOURCES aisle_test_scene.cc
  DEPS rackscan_sim_camera)

rackscan_add_test(triangle_rasterizer_test
  SOURCES triangle_rasterizer_test.cc
  DEPS rackscan_sim_camera
  LABEL unit)

rackscan_add_test(camera_renderer_test
  SOURCES camera_renderer_test.cc
  DEPS rackscan_sim_camera rackscan_sim_camera_test_scene
  LABEL unit)

rackscan_add_benchmark(camera_renderer_benchmark
  SOURCES camera_renderer_benchmark.cc
  DEPS rackscan_sim_camera rackscan_sim_camera_test_scene)

# build/bin/rackscan-camera-demo: renders the aisle test scene to PNG (how docs/images/camera_*.png were made).
rackscan_add_executable(rackscan-camera-demo
  SOURCES camera_render_demo_main.cc
  DEPS rackscan_sim_camera rackscan_sim_camera_test_scene ${OpenCV_LIBS})
