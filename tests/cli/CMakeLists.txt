wmfc_test(test_cli
  SOURCES cli_test.cpp
  DEPS wmfc_core
  USES_BINARY)
wmfc_test(test_pipeline
  SOURCES pipeline_test.cpp
  DEPS wmfc_core
  LABEL integration
  USES_BINARY
  TIMEOUT 1800)
# The live runtime tests build their detector with the detector setup of the binary itself.
set(WMFC_LIVE_FIXTURE_SOURCES
  ${PROJECT_SOURCE_DIR}/cli/detector.cpp ${PROJECT_SOURCE_DIR}/cli/experiment.cpp)
wmfc_test(test_monitor
  SOURCES monitor_test.cpp ${WMFC_LIVE_FIXTURE_SOURCES}
  DEPS wmfc_eval wmfc_training CLI11::CLI11
  USES_BINARY
  TIMEOUT 120)
wmfc_test(test_serve
  SOURCES serve_test.cpp ${WMFC_LIVE_FIXTURE_SOURCES}
  DEPS wmfc_eval wmfc_training CLI11::CLI11
  USES_BINARY
  TIMEOUT 120)
