wmfc_test(test_cli
  SOURCES cli_test.cpp
  DEPS wmfc_eval wmfc_training
  USES_BINARY)
# Data-parallel training through `wmfc launch` (loopback; about 20 s).
wmfc_test(test_launch
  SOURCES launch_test.cpp
  DEPS wmfc_core
  USES_BINARY
  TIMEOUT 300)
wmfc_test(test_pipeline
  SOURCES pipeline_test.cpp
  DEPS wmfc_core
  LABEL integration
  USES_BINARY
  TIMEOUT 1800)
# The live runtime tests build their detector with the detector setup of the binary itself
# (wmfc_pipeline) and run the binary.
wmfc_test(test_live
  SOURCES monitor_test.cpp bad_inputs_test.cpp
  DEPS wmfc_pipeline
  USES_BINARY
  TIMEOUT 120)
# `wmfc ros` against a real roscore (Debian's ros-core) that each test starts: 5 to 15 s a test,
# most of it the master starting.
if(WMFC_HAVE_ROS)
  find_program(ROSCORE_PROGRAM roscore)
  wmfc_test(test_ros_node
    SOURCES ros_node_test.cpp
    DEPS wmfc_pipeline
    USES_BINARY
    TIMEOUT 120)
  target_compile_definitions(test_ros_node PRIVATE WMFC_ROSCORE="${ROSCORE_PROGRAM}")
else()
  # A build without the node refuses `wmfc ros` (exit 2) before it reads the bands: this file is
  # none.
  add_test(NAME RosNode.BuiltWithoutRosSupportRefusesTheCommand
    COMMAND sh -c "\"$0\" ros --bands \"$1\" --image-topic /camera/image_raw --fps 10; echo exit $?"
            $<TARGET_FILE:wmfc> ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt)
  set_tests_properties(RosNode.BuiltWithoutRosSupportRefusesTheCommand PROPERTIES LABELS unit
    TIMEOUT 60 PASS_REGULAR_EXPRESSION
    "wmfc: error: this wmfc was built without ROS support \\(install libroscpp-dev.*exit 2")
endif()
# The crash test (scripts/crash_test.sh) with 4 kills per command instead of 20, one of them
# during an atomic write: about 2 minutes on 2 shared cores.
add_test(NAME crash_test_4_kills COMMAND ${PROJECT_SOURCE_DIR}/scripts/crash_test.sh 4)
set_tests_properties(crash_test_4_kills PROPERTIES LABELS integration TIMEOUT 900
  ENVIRONMENT WMFC_BINARY=$<TARGET_FILE:wmfc>)
# `wmfc monitor` on a real RTSP server (GStreamer's, tests/cli/rtsp_server.py): the file's lines,
# a restart mid-stream, a server that never returns, one that stalls; about 20 s, the streams
# paced in real time.
wmfc_test(test_rtsp
  SOURCES rtsp_test.cpp
  DEPS wmfc_pipeline
  LABEL integration
  USES_BINARY
  TIMEOUT 180)
