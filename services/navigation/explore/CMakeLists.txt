# services/navigation/explore: exploration policies, the training environment, PPO.

# The ego image (../ego_image.cc) is compiled into services/navigation's rackscan_navigation_core, defined before
# this folder is added; a stand-alone library of the same source is only made when that target is absent.
if(TARGET rackscan_navigation_core)
  set(RACKSCAN_EGO_IMAGE_LIB rackscan_navigation_core)
else()
  rackscan_add_library(rackscan_ego_image
    SOURCES ${CMAKE_SOURCE_DIR}/services/navigation/ego_image.cc
    DEPS Eigen3::Eigen)
  set(RACKSCAN_EGO_IMAGE_LIB rackscan_ego_image)
endif()

# The 2D training environment, the frontier and random backends and the evaluation runner (no libtorch).
rackscan_add_library(rackscan_exploration_core
  SOURCES action_shield.cc exploration_runner.cc frontier_policy.cc training_env.cc
  DEPS ${RACKSCAN_EGO_IMAGE_LIB} rackscan_kinematics absl::status absl::statusor absl::strings Eigen3::Eigen
       opencv_core opencv_imgproc)

# The policy network, the rl backend and the factory of ../exploration_policy.h (libtorch).
rackscan_add_library(rackscan_exploration
  SOURCES exploration_policy_factory.cc policy_network.cc rl_policy.cc
  DEPS rackscan_exploration_core rackscan_torch spdlog::spdlog absl::status absl::statusor absl::strings)
target_compile_definitions(rackscan_exploration PRIVATE
  RACKSCAN_EXPLORE_POLICY_DIR="${CMAKE_CURRENT_SOURCE_DIR}/policy")

# PPO training.
rackscan_add_library(rackscan_ppo
  SOURCES ppo_trainer.cc
  DEPS rackscan_exploration rackscan_torch absl::status absl::statusor absl::strings)

rackscan_add_executable(rackscan-train-policy
  SOURCES train_policy_main.cc
  DEPS rackscan_ppo absl::strings)

# Draws curve.csv of rackscan-train-policy into a PNG.
rackscan_add_executable(rackscan-plot-training-curve
  SOURCES plot_training_curve_main.cc
  DEPS opencv_core opencv_imgproc opencv_imgcodecs absl::strings)

rackscan_add_eval(rackscan_explore_eval
  SOURCES explore_eval.cc
  DEPS rackscan_exploration rackscan_exploration_core rackscan_sim_exploration nlohmann_json::nlohmann_json)

rackscan_add_benchmark(policy_benchmark
  SOURCES policy_benchmark.cc
  DEPS rackscan_exploration rackscan_exploration_core rackscan_torch)

rackscan_add_test(exploration_core_test
  SOURCES action_shield_test.cc training_env_test.cc frontier_policy_test.cc
  DEPS rackscan_exploration_core
  LABEL unit)

rackscan_add_test(exploration_policy_test
  SOURCES exploration_policy_test.cc ppo_trainer_test.cc
  DEPS rackscan_ppo rackscan_exploration rackscan_exploration_core rackscan_torch
  LABEL unit)

# The evaluation in short form: a few warehouses, a few simulated minutes.
rackscan_add_test(explore_eval_test
  SOURCES explore_eval_test.cc
  DEPS rackscan_exploration rackscan_exploration_core
  LABEL eval)
