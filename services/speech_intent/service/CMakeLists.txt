# services/speech_intent/service: the gRPC adapter (rackscan.v1.SpeechIntentService) and the dispatch of
# intents to navigation and inventory mapping.
rackscan_add_library(rackscan_speech_service
  SOURCES intent_dispatcher.cc speech_intent_service.cc
  DEPS rackscan_speech rackscan_server rackscan_client_channel rackscan_request_syntax rackscan_proto absl::strings absl::str_format)

rackscan_add_executable(rackscan-speech-intent SOURCES speech_intent_main.cc DEPS rackscan_speech_service)

rackscan_add_test(speech_service_test SOURCES speech_intent_service_test.cc DEPS rackscan_speech_service
  LABEL unit)
