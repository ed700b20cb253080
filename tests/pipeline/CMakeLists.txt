wmfc_test(test_detector
  SOURCES detector_test.cpp inspection_test.cpp live_json_test.cpp score_cache_test.cpp
          shard_test.cpp
  DEPS wmfc_pipeline)
# The installed package and the example clients (examples/robot_client): installs into a
# temporary prefix and builds the example against it, about a minute.
wmfc_test(test_package
  SOURCES package_test.cpp
  DEPS wmfc_pipeline
  LABEL integration
  USES_BINARY
  TIMEOUT 900)
target_compile_definitions(test_package PRIVATE WMFC_BUILD_DIR="${PROJECT_BINARY_DIR}")
