wmfc_library(wmfc_core
  SOURCES
    artifacts.cpp classes.cpp config.cpp distributed.cpp interrupt.cpp launcher.cpp logging.cpp manifest.cpp parallel.cpp progress.cpp runtime.cpp tensor.cpp
    text.cpp
    video.cpp zip_archive.cpp image.cpp
  PUBLIC_DEPS
    wmfc_torch ${OpenCV_LIBS} yaml-cpp spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json
    Threads::Threads
  PRIVATE_DEPS
    ${CMAKE_DL_LIBS} ZLIB::ZLIB gloo)
# It defines USE_C10D_GLOO for LibTorch's Gloo header; the other sources need not see that.
set_source_files_properties(distributed.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
