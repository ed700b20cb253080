# Every command is in the library wmfc_cli, which the live-runtime tests link as well; the binary
# is main.cpp on top of it.
file(GLOB WMFC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM WMFC_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
set(WMFC_CLI_LIBS wmfc_core)
foreach(lib wmfc_reading wmfc_models wmfc_losses wmfc_training wmfc_calibration wmfc_eval wmfc_simulator wmfc_pipeline wmfc_serve wmfc_bench)
  if(TARGET ${lib})
    list(APPEND WMFC_CLI_LIBS ${lib})
  endif()
endforeach()
wmfc_library(wmfc_cli
  SOURCES ${WMFC_CLI_SOURCES}
  PUBLIC_DEPS ${WMFC_CLI_LIBS} CLI11::CLI11)
target_compile_definitions(wmfc_cli PRIVATE WMFC_VERSION="${PROJECT_VERSION}")

add_executable(wmfc main.cpp)
target_include_directories(wmfc PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(wmfc PRIVATE WMFC_VERSION="${PROJECT_VERSION}")
target_link_libraries(wmfc PRIVATE wmfc_cli)
target_precompile_headers(wmfc REUSE_FROM wmfc_pch)
# The binary lands at build/wmfc, the path the README and scripts use.
set_target_properties(wmfc PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
