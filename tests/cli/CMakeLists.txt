wmfc_test(test_cli
  SOURCES cli_test.cpp scripts_test.cpp
  DEPS wmfc_core
  USES_BINARY)
wmfc_test(test_pipeline
  SOURCES pipeline_test.cpp
  DEPS wmfc_core
  LABEL integration
  USES_BINARY
  TIMEOUT 1800)
# The live runtime tests build their detector with the detector setup of the binary itself
# (wmfc_cli) and run the binary.
wmfc_test(test_live
  SOURCES detector_test.cpp monitor_test.cpp serve_test.cpp
  DEPS wmfc_cli
  USES_BINARY
  TIMEOUT 120)
