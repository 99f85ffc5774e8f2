# services/speech_intent/adapt: acoustic adaptation of the PocketSphinx model (train_map.sh and its helper).
rackscan_add_library(rackscan_speech_adapt
  SOURCES sendump_mixture_weights.cc
  DEPS absl::status absl::statusor absl::strings)
rackscan_add_executable(rackscan-sendump-to-mixw SOURCES sendump_to_mixw_main.cc DEPS rackscan_speech_adapt)
rackscan_add_executable(rackscan-mixw-to-sendump SOURCES mixw_to_sendump_main.cc DEPS rackscan_speech_adapt)
rackscan_add_test(speech_sendump_mixture_weights_test SOURCES sendump_mixture_weights_test.cc
  DEPS rackscan_speech_adapt LABEL unit)
# Runs train_map.sh for real on the small espeak-ng set (sphinxtrain from deploy/install_deps.sh).
rackscan_add_test(speech_train_map_test SOURCES train_map_test.cc DEPS rackscan_speech_adapt LABEL integration
  TIMEOUT 300)
add_dependencies(speech_train_map_test rackscan-sendump-to-mixw rackscan-mixw-to-sendump)
