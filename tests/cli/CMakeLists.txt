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
