# services/speech_intent: speech-command recognition and intent parsing (library rackscan_speech, no gRPC).

# PocketSphinx 5prealpha from Debian (libpocketsphinx-dev, libsphinxbase-dev). Not through pkg_check_modules:
# sphinxbase.pc names an include folder the package does not ship, which breaks an IMPORTED_TARGET. The headers
# are included as <pocketsphinx.h> (which itself includes <pocketsphinx_export.h> and <sphinxbase/...>), so the
# two folders that really exist go on the include path.
find_path(RACKSCAN_POCKETSPHINX_INCLUDE_DIR pocketsphinx.h PATH_SUFFIXES pocketsphinx REQUIRED)
find_path(RACKSCAN_SPHINXBASE_INCLUDE_DIR sphinxbase/cmd_ln.h PATH_SUFFIXES ${CMAKE_LIBRARY_ARCHITECTURE} REQUIRED)
find_library(RACKSCAN_POCKETSPHINX_LIBRARY pocketsphinx REQUIRED)
find_library(RACKSCAN_SPHINXBASE_LIBRARY sphinxbase REQUIRED)
add_library(rackscan_speech_pocketsphinx INTERFACE)
target_include_directories(rackscan_speech_pocketsphinx SYSTEM INTERFACE
  ${RACKSCAN_POCKETSPHINX_INCLUDE_DIR} ${RACKSCAN_SPHINXBASE_INCLUDE_DIR})
target_link_libraries(rackscan_speech_pocketsphinx INTERFACE
  ${RACKSCAN_POCKETSPHINX_LIBRARY} ${RACKSCAN_SPHINXBASE_LIBRARY} m)

rackscan_add_library(rackscan_speech
  SOURCES audio.cc command_listener.cc endpointer.cc intent.cc intent_grammar.cc manifest_evaluation.cc pocketsphinx_recognizer.cc
    pronunciation_dictionary.cc
  DEPS absl::status absl::statusor absl::strings absl::span rackscan_speech_adapt)
target_link_libraries(rackscan_speech PRIVATE rackscan_speech_pocketsphinx)
target_compile_definitions(rackscan_speech PRIVATE
  RACKSCAN_SPEECH_ADAPTED_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/model/espeak_map")

rackscan_add_eval(rackscan_speech_eval
  SOURCES speech_eval.cc
  DEPS rackscan_speech nlohmann_json::nlohmann_json)

rackscan_add_test(speech_audio_test SOURCES audio_test.cc DEPS rackscan_speech LABEL unit)
rackscan_add_test(speech_endpointer_test SOURCES endpointer_test.cc DEPS rackscan_speech LABEL unit)
rackscan_add_test(speech_pronunciation_dictionary_test SOURCES pronunciation_dictionary_test.cc DEPS rackscan_speech LABEL unit)
rackscan_add_test(speech_intent_grammar_test SOURCES intent_grammar_test.cc DEPS rackscan_speech LABEL unit)
# Generates a small espeak-ng/sox test set in a temporary folder and decodes it with PocketSphinx.
rackscan_add_test(speech_recognizer_test SOURCES speech_recognizer_test.cc DEPS rackscan_speech LABEL integration TIMEOUT 300)
add_subdirectory(adapt)
add_subdirectory(service)
