cmake_minimum_required(VERSION 3.22)
project(wmfc VERSION 0.1.0 LANGUAGES CXX)

# ---- build settings -------------------------------------------------------------------------
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(WMFC_SANITIZE "" CACHE STRING "Comma-separated sanitizers, e.g. address,undefined")
option(WMFC_BUILD_TESTS "Build the GoogleTest suite" ON)
# libFuzzer targets under fuzz/ (clang only): every library is compiled with coverage feedback
# and AddressSanitizer + UndefinedBehaviorSanitizer. Use its own build folder (scripts/fuzz.sh).
option(WMFC_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan everywhere)" OFF)
# Unity builds compile each target's sources in batches of 8: every translation unit pays ~4 s to
# load the LibTorch precompiled header and compiles the same LibTorch templates again, so batches
# cut a clean build from ~12.5 to ~5.5 minutes on 2 cores. OFF compiles one file at a time.
option(WMFC_UNITY_BUILD "Compile each target's sources in batches (faster clean builds)" ON)
if(WMFC_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()

# ---- dependencies (all from Debian's archive, see scripts/install_deps.sh) ----------------------
find_package(Torch REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
# Gloo (Debian's libgloo-dev): the headers of LibTorch's c10d Gloo process group (core/distributed.h).
find_package(Gloo REQUIRED)
# cpp-httplib (Debian's libcpp-httplib-dev, for serve/ and bench/'s clients) is a compiled
# library; its pkg-config file carries the feature macros the library was built with, which must
# match the header's.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The compressions of MCAP chunks (core/mcap.h): libzstd-dev, liblz4-dev.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
# ROS 1 bags (core/ros_bag.h) through Debian's rosbag_storage (librosbag-dev, libsensor-msgs-dev),
# an optional component: without it a bag is refused with "built without ROS bag support".
# Debian's rosbag headers include pluginlib's, class_loader's and their dependencies' headers
# from folders of their own (/usr/include/pluginlib/pluginlib/…), and its pkg-config files name a
# pluginlib.pc that Debian does not ship, so the parts are found one by one.
option(WMFC_ROSBAG "Read ROS 1 bags when librosbag-dev and libsensor-msgs-dev are installed" ON)
set(WMFC_HAVE_ROSBAG OFF)
if(WMFC_ROSBAG)
  find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h)
  find_path(SENSOR_MSGS_INCLUDE_DIR sensor_msgs/Image.h)
  set(rosbag_found ${ROSBAG_INCLUDE_DIR} ${SENSOR_MSGS_INCLUDE_DIR})
  set(rosbag_includes)
  foreach(part pluginlib class_loader rcpputils rcutils ament_index_cpp)
    find_path(ROSBAG_${part}_DIR ${part} PATH_SUFFIXES ${part})
    list(APPEND rosbag_includes ${ROSBAG_${part}_DIR})
    list(APPEND rosbag_found ${ROSBAG_${part}_DIR})
  endforeach()
  set(rosbag_libraries)
  foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge roslz4
          boost_filesystem)
    find_library(ROSBAG_${lib}_LIBRARY ${lib})
    list(APPEND rosbag_libraries ${ROSBAG_${lib}_LIBRARY})
    list(APPEND rosbag_found ${ROSBAG_${lib}_LIBRARY})
  endforeach()
  if(NOT "${rosbag_found}" MATCHES "NOTFOUND")
    set(WMFC_HAVE_ROSBAG ON)
    set(WMFC_ROSBAG_INCLUDE_DIRS ${rosbag_includes})
    set(WMFC_ROSBAG_LIBRARIES ${rosbag_libraries})
  endif()
endif()
message(STATUS "wmfc: ROS bag support ${WMFC_HAVE_ROSBAG}")
# The ROS 1 node (`wmfc ros`, pipeline/ros_node.h) through Debian's roscpp (libroscpp-dev,
# libstd-msgs-dev, libtopic-tools-dev), optional on top of the bag support, whose image decoding
# it shares: without it `wmfc ros` fails with "built without ROS support".
option(WMFC_ROS "Build the ROS 1 node (wmfc ros) when roscpp, std_msgs and topic_tools are installed"
  ON)
set(WMFC_HAVE_ROS OFF)
if(WMFC_ROS AND WMFC_HAVE_ROSBAG)
  pkg_check_modules(ROSCPP QUIET IMPORTED_TARGET roscpp)
  find_path(STD_MSGS_INCLUDE_DIR std_msgs/String.h)
  find_path(TOPIC_TOOLS_INCLUDE_DIR topic_tools/shape_shifter.h)
  find_library(ROS_topic_tools_LIBRARY topic_tools)
  if(ROSCPP_FOUND AND STD_MSGS_INCLUDE_DIR AND TOPIC_TOOLS_INCLUDE_DIR AND ROS_topic_tools_LIBRARY)
    set(WMFC_HAVE_ROS ON)
    set(WMFC_ROS_LIBRARIES PkgConfig::ROSCPP ${ROS_topic_tools_LIBRARY})
  endif()
endif()
message(STATUS "wmfc: ROS node ${WMFC_HAVE_ROS}")
if(WMFC_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()

# LibTorch's ABI flag goes on every translation unit so that one precompiled header serves all.
set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} ${TORCH_CXX_FLAGS}")
add_compile_options(-Wall -Wextra)
if(WMFC_UNITY_BUILD AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # In a batch every source but the first is an included file, for which GCC warns about types in
  # anonymous namespaces used by other types; in a source compiled on its own that is no concern.
  add_compile_options(-Wno-subobject-linkage)
endif()
if(WMFC_SANITIZE)
  add_compile_options(-fsanitize=${WMFC_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${WMFC_SANITIZE})
  # Whatever links the installed static libraries needs the sanitizers' runtimes too (the
  # package test builds examples/robot_client against them): wmfc_torch carries the flag out.
  set(WMFC_SANITIZE_LINK_OPTION -fsanitize=${WMFC_SANITIZE})
endif()

if(WMFC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "WMFC_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++, as scripts/fuzz.sh does")
  endif()
  # Undefined behaviour aborts (no recovery) so that libFuzzer records the input.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/wmfc.cmake)

# ---- libraries, one per folder (DESIGN §2) -----------------------------------------------------
foreach(dir core reading models losses training calibration eval simulator pipeline serve bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(cli)
include(cmake/install.cmake)

if(WMFC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WMFC_FUZZ OR WMFC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(fuzz)
endif()
