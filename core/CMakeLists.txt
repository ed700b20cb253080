wmfc_library(wmfc_core
  SOURCES
    artifacts.cpp classes.cpp config.cpp distributed.cpp interrupt.cpp launcher.cpp logging.cpp manifest.cpp parallel.cpp progress.cpp runtime.cpp tensor.cpp
    text.cpp
    video.cpp zip_archive.cpp image.cpp recording.cpp ros_bag.cpp mcap.cpp
  PUBLIC_DEPS
    wmfc_torch ${OpenCV_LIBS} yaml-cpp spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json
    Threads::Threads
  PRIVATE_DEPS
    ${CMAKE_DL_LIBS} ZLIB::ZLIB gloo PkgConfig::ZSTD PkgConfig::LZ4)
# It defines USE_C10D_GLOO for LibTorch's Gloo header; the other sources need not see that.
set_source_files_properties(distributed.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# ROS bags (CMakeLists.txt, WMFC_ROSBAG): only ros_bag.cpp sees the ROS headers.
set_source_files_properties(ros_bag.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON
  SKIP_PRECOMPILE_HEADERS ON)
if(WMFC_HAVE_ROSBAG)
  set_property(SOURCE ros_bag.cpp APPEND PROPERTY COMPILE_DEFINITIONS WMFC_HAVE_ROSBAG)
  set_property(SOURCE ros_bag.cpp APPEND PROPERTY INCLUDE_DIRECTORIES ${WMFC_ROSBAG_INCLUDE_DIRS})
  target_link_libraries(wmfc_core PRIVATE ${WMFC_ROSBAG_LIBRARIES})
endif()
