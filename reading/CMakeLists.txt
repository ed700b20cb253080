# The gauge reader (`wmfc read`): dial outlines, dial finding, needle reading. OpenCV only, so it
# does not take the LibTorch precompiled header the other libraries share.
add_library(wmfc_reading STATIC dial.cpp reader.cpp)
target_include_directories(wmfc_reading PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmfc_reading PUBLIC ${OpenCV_LIBS})
