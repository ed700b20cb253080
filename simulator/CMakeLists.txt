# The gauge-inspection simulator (`wmfc synth`): OpenCV, core and the gauge reader, no LibTorch headers.
file(GLOB WMFC_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
wmfc_library(wmfc_simulator
  SOURCES ${WMFC_SYNTH_SOURCES}
  PUBLIC_DEPS wmfc_core wmfc_reading)
