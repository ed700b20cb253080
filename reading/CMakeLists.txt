# The gauge reader (`wmfc read`): dial outlines, dial finding, needle reading. OpenCV only, so it
# does not take the LibTorch precompiled header the other libraries share.
add_library(wmfc_reading STATIC dial.cpp reader.cpp)
wmfc_public_headers(wmfc_reading)
target_link_libraries(wmfc_reading PUBLIC ${OpenCV_LIBS})
