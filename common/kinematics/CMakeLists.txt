# common/kinematics: the kinematic bicycle model of the AGV and the 15 discrete actions.
rackscan_add_library(rackscan_kinematics
  SOURCES bicycle_model.cc
  DEPS absl::status absl::statusor absl::strings Eigen3::Eigen)

rackscan_add_test(bicycle_model_test
  SOURCES bicycle_model_test.cc
  DEPS rackscan_kinematics
  LABEL unit)
