# A robot's program that links the installed detector (docs/embedding.md):
#   cmake --install build --prefix /opt/wmfc
#   cmake -S examples/robot_client -B build-robot -DCMAKE_PREFIX_PATH=/opt/wmfc
#   cmake --build build-robot && build-robot/robot_client runs/paper/256x144/bands.json video.mp4
cmake_minimum_required(VERSION 3.22)
project(robot_client LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(wmfc 0.1 REQUIRED)
add_executable(robot_client main.cpp)
target_link_libraries(robot_client PRIVATE wmfc::pipeline)
